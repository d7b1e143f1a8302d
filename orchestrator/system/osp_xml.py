"""What every reader of OSP's XML files shares (orchestrator.system.osp, osp_functions, osp_groups, ecco_settings):
an element's name without its namespace, its child elements, and a number read from its text."""
from __future__ import annotations

from .ssp_structure import checked_number


def tag(el) -> str:
    """The element's name without its namespace (``{ns}Simulator`` -> ``Simulator``)."""
    return el.tag.split("}", 1)[1] if isinstance(el.tag, str) and el.tag.startswith("{") else el.tag


def elements(el) -> list:
    """The child elements of ``el`` (no comments, no processing instructions)."""
    return [c for c in el if isinstance(c.tag, str)]


def number(text, where: str, positive: bool = False) -> float:
    """``text`` as a finite number (> 0 if ``positive``); ScenarioError at ``where`` names the text otherwise."""
    return checked_number(text, where, positive)
