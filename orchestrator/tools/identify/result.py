"""What :func:`orchestrator.identify` returns (:class:`IdentifyResult`)."""
from __future__ import annotations


class IdentifyResult:
    """A finished fit: ``estimates`` ({name: {"estimate", "stderr", "ci95", "ci99", "start", "bounds"}}, own
    units), ``covariance`` (numpy array, in the order of ``names``), ``summary`` (identify.json's data),
    :meth:`to_pandas` (one row per estimate) and :meth:`plot` (identify.png's Figure)."""

    def __init__(self, fit, summary: dict):
        self.fit, self.summary = fit, summary
        self.names = list(fit.problem.names)
        self.estimates = summary["estimates"]
        self.covariance = fit.covariance

    def to_pandas(self):
        import pandas as pd

        rows = [{"name": n, **{k: v for k, v in e.items() if k not in ("ci95", "ci99", "bounds")},
                 "ci95_low": e["ci95"][0], "ci95_high": e["ci95"][1], "ci99_low": e["ci99"][0],
                 "ci99_high": e["ci99"][1], "low": e["bounds"][0], "high": e["bounds"][1]}
                for n, e in self.estimates.items()]
        return pd.DataFrame(rows)

    def plot(self):
        from .plot import fit_figure

        return fit_figure(self.fit.problem, self.fit.answer, "fit")

    def __repr__(self):
        inner = ", ".join(f"{n}={e['estimate']:.6g}+-{e['stderr']:.2g}" for n, e in self.estimates.items())
        return f"<IdentifyResult: {inner}>"
