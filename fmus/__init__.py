"""Thin pythonfmu adapters that turn ``components`` into FMI 2.0 co-simulation FMUs.

``sources/`` holds the three slave scripts and the helper module they share;
each built FMU carries them, a copy of ``components`` and a
``resources/requirements.txt``. :func:`fmus.build.build_fmus` builds them.
"""
