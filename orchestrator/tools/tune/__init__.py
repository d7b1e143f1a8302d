"""PID gains found by co-simulation on any plant FMU (``delta-cosim tune``), trials on Dask.

A study tunes the parameters of one FMU instance, the controller (``[tune]`` in the scenario: :mod:`.spec`),
against the tracking error between the scenario's ``[metrics] reference`` and ``measured``, with optuna's TPE
sampler (:mod:`.study`). Each trial is one Dask task (:mod:`.task`) whose co-simulations run in a host process
on its worker (:mod:`.host`), kept from one trial to the next, so that its FMUs are loaded once and an FMU that
crashes takes only its trial with it. A trial is the nominal run and the robustness runs (every gain doubled;
one more step of delay), each a co-simulation of the plant FMU itself, so the study works whatever is inside
the plant: a trial that breaks a constraint (:mod:`.trial`) is infeasible, not the end of the study.

The modules: :mod:`.spec` (the ``[tune]`` table and the search space), :mod:`.problem` (the study prepared
before its first trial), :mod:`.trial` (a trial's runs and its outcome), :mod:`.task` and :mod:`.host` (the
worker side), :mod:`.study` (the search), :mod:`.outputs` (tune.csv, tune.json, tuned.toml), :mod:`.plot`
(tune.png), :mod:`.progress`, :mod:`.result` (what :func:`orchestrator.tune` returns) and :mod:`.command`
(``delta-cosim tune``). ``delta-cosim`` imports only :mod:`.command` as it starts, and a host process only
:mod:`.host`.
"""
