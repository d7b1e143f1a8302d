"""A candidate's simulated signals at the log's rows (:func:`simulated`) and their NRMSE against the log
(:func:`nrmse`): RMSE divided by the standard deviation of the logged signal, a fraction, per signal."""
from __future__ import annotations

import math

import numpy as np


def simulated(answer: dict, columns: list) -> dict:
    """{column: the simulated values at the log's rows} of a host's answer (its runs' records, in order)."""
    runs = answer["runs"]
    return {c: np.concatenate([r["record"][c] for r in runs]) for c in columns if c in runs[0]["record"]}


def nrmse(sim: dict, log, rows) -> dict:
    """{column: RMSE of simulated - logged over ``rows``, divided by the logged signal's standard deviation}."""
    out = {}
    for c, values in sim.items():
        logged = log[c][rows]
        spread = float(np.std(logged))
        rmse = float(np.sqrt(np.mean((values - logged) ** 2)))
        out[c] = rmse / spread if spread > 0 else math.inf
    return out
