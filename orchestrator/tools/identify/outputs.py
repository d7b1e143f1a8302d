"""What a fit leaves in its folder: identify.json (:func:`summary`), identified.toml (:func:`identified_document`),
identify.png and identify_validation.png (:mod:`.plot`), written by :func:`write_outputs`; and the closing
table the command prints (:func:`closing`)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ...common.process import write_file
from ..sweep.toml_writer import toml_text
from ..tune.outputs import finite, relative_paths
from ..tune.trial import with_values
from .fit import Z95, Z99, Fit
from .problem import PLANT
from .signals import nrmse, simulated

JSON_NAME, TOML_NAME, PLOT_NAME, VALIDATION_PLOT = ("identify.json", "identified.toml", "identify.png",
                                                     "identify_validation.png")
CORRELATION_LIMIT = 0.95
"""|r| above which two estimates are reported as not separable from the log."""


def correlation(fit: Fit) -> tuple:
    """(the correlation matrix of the estimates, the warnings for pairs with |r| > CORRELATION_LIMIT)."""
    r = fit.correlation
    names = fit.problem.names
    warnings = [f"{n}: not determined by this log (its standard error is infinite)" for n in fit.undetermined]
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if abs(r[i, j]) > CORRELATION_LIMIT:
                warnings.append(f"{names[i]} and {names[j]}: r = {r[i, j]:.3f}: not separable from this log")
    return r, warnings


def estimates_table(fit: Fit) -> dict:
    """identify.json's ``estimates``: each name with its estimate, standard error, 95 % and 99 % intervals, start
    and bounds (own units)."""
    out = {}
    for e, value, var in zip(fit.problem.estimates, fit.values.tolist(), np.diag(fit.covariance).tolist()):
        se = math.sqrt(max(var, 0.0))
        out[e.name] = {"estimate": float(value), "stderr": se, "ci95": [value - Z95 * se, value + Z95 * se],
                       "ci99": [value - Z99 * se, value + Z99 * se], "start": e.start, "bounds": [e.low, e.high]}
    return out


def summary(fit: Fit, validation=None) -> dict:
    """identify.json's data. ``validation``: {"nrmse": {...}, "log", "scenario"} of the validation run, or None."""
    p = fit.problem
    r, warnings = correlation(fit)
    fitted = nrmse(simulated(fit.answer, [c for _, cols in p.groups() for c in cols]), p.log, p.rows())
    data = {"estimates": estimates_table(fit),
            "correlation": {"names": p.names, "matrix": np.nan_to_num(r).tolist(), "warnings": warnings},
            "fit": {"nrmse": fitted, "nrmse_max": max(fitted.values())},
            "validation": None if validation is None else {**validation,
                                                           "nrmse_max": max(validation["nrmse"].values())},
            "undetermined": list(fit.undetermined),
            "noise": {k: fit.noise[k] for k, _ in p.groups()}, "noise_given": sorted(p.noise),
            "method": p.method, "window_s": p.window if p.method == "replay" else None,
            "log": str(p.log.path), "scenario": str(p.path), "span": {"start_time_s": p.span[0], "stop_time_s": p.span[1]},
            "evaluations": fit.evaluations, "passes": fit.passes, "wall_time_s": fit.wall_time_s,
            "status": fit.status, "notes": list(p.notes)}
    return data


def identified_document(fit: Fit, out: Path) -> dict:
    """identified.toml's data: the scenario with the estimates as the plant's parameters, paths relative to
    ``out``."""
    values = {n: float(v) for n, v in zip(fit.problem.names, fit.values)}
    return relative_paths(with_values(fit.problem.document, PLANT, values), out)


def write_outputs(fit: Fit, out: Path, validation=None, validation_answer=None, validation_problem=None) -> dict:
    """identify.json, identified.toml, identify.png (and identify_validation.png) into ``out``."""
    from .plot import fit_plot

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = summary(fit, validation)
    write_file(out / JSON_NAME, json.dumps(finite(data), indent=2, allow_nan=False) + "\n")
    head = f"# {TOML_NAME}: {fit.problem.path.name} with the plant parameters delta-cosim identify fitted to " \
           f"{fit.problem.log.path.name}\n"
    write_file(out / TOML_NAME, head + toml_text(identified_document(fit, out)))
    fit_plot(fit.problem, fit.answer, out / PLOT_NAME, "fit")
    if validation_answer is not None:
        fit_plot(validation_problem, validation_answer, out / VALIDATION_PLOT, "validation")
    return data


def closing(data: dict, out) -> str:
    """The summary table: each name with its estimate, its 95 % interval and its start; the fit's and the
    validation's largest NRMSE; the warnings; where the files are."""
    lines = [f"{'parameter':24s}{'estimate':>14s}{'95 % interval':>32s}{'start':>12s}"]
    for name, e in data["estimates"].items():
        lo, hi = e["ci95"]
        interval = "not determined" if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)) \
            else f"[{lo:.6g}, {hi:.6g}]"
        lines.append(f"{name:24s}{e['estimate']:14.6g}{interval:>32s}{e['start']:12.6g}")
    lines.append(f"fit: largest NRMSE {data['fit']['nrmse_max']:.3g}, {data['evaluations']} co-simulations in "
                 f"{data['wall_time_s']:.1f} s ({data['status']})")
    checked = data["validation"]
    if checked and checked["status"] == "ok":
        lines.append(f"validation ({Path(checked['log']).name}): largest NRMSE {checked['nrmse_max']:.3g}")
    elif checked:
        lines.append(f"validation ({Path(checked['log']).name}): {checked['status']}")
    lines += [f"warning: {w}" for w in data["correlation"]["warnings"]] + [f"note: {n}" for n in data["notes"]]
    lines.append(f"written to {out}/ ({JSON_NAME}, {TOML_NAME}, {PLOT_NAME}"
                 + (f", {VALIDATION_PLOT}" if checked and checked["status"] == "ok" else "") + ")")
    return "\n".join(lines)
