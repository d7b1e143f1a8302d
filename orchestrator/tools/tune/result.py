"""What :func:`orchestrator.tune` returns (:class:`TuneResult`): the baseline and the best trial, the rows of
tune.csv, the tuned scenario and the study's figure."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Found:
    """A trial's gains ({element: value}, e.g. ``{"Kp[1]": 120.0, ...}``), its objective (rad, or rad*s for
    ``iae``; None when its run failed), its number and its status ("ok" or why it is infeasible)."""

    gains: dict
    objective: float
    trial: int
    status: str


class TuneResult:
    """A finished study: ``best`` and ``baseline`` (:class:`Found`; ``best`` None when no trial was feasible),
    ``scenario`` (the Scenario with the best gains, the scenario's own stop time), ``summary`` (tune.json's
    data), :meth:`to_pandas` (the rows of tune.csv) and :meth:`plot` (tune.png's Figure). ``interrupted``: Ctrl-C
    ended the study early; what it holds is the trials that finished before."""

    def __init__(self, study, summary: dict):
        self.study, self.summary, self.interrupted = study, summary, study.interrupted
        found = lambda t: Found(dict(t.values), t.outcome.objective, t.number, t.outcome.status)  # noqa: E731
        self.baseline = found(study.baseline)
        self.best = found(study.best) if study.best is not None else None

    @property
    def scenario(self):
        """The tuned Scenario (the baseline's gains when no trial was feasible)."""
        chosen = self.study.best or self.study.baseline
        return self.study.problem.scenario.with_parameters(self.study.problem.spec.controller, **chosen.values)

    def to_pandas(self):
        """The rows of tune.csv as a pandas DataFrame, one row per trial."""
        import pandas as pd

        from .outputs import table_rows

        return pd.DataFrame(table_rows(self.study))

    def plot(self):
        """tune.png's matplotlib Figure (:func:`~orchestrator.tools.tune.plot.study_figure`)."""
        from .plot import study_figure

        return study_figure(self.study)

    def __repr__(self):
        best = "none feasible" if self.best is None else f"{self.best.objective!r} (trial {self.best.trial})"
        return f"<TuneResult: {len(self.study.trials)} trials, baseline {self.baseline.objective!r}, best {best}>"
