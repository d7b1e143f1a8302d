"""What a study leaves in its folder: tune.csv (:func:`table_rows`, one row per trial), tune.json
(:func:`summary`), tuned.toml (:func:`tuned_document`) and tune.png (:mod:`.plot`), written by
:func:`write_outputs`; and the closing lines the command prints (:func:`closing`)."""
from __future__ import annotations

import csv
import io
import json
import math
import os
import statistics
from pathlib import Path

from fmus import BUILT_IN

from ...common.process import write_file
from ..sweep.table import cell
from ..sweep.toml_writer import toml_text
from .spec import ROBUST_RATIO, UNITS
from .study import Study, Trial
from .trial import with_values

CSV_NAME, JSON_NAME, TOML_NAME, PLOT_NAME = "tune.csv", "tune.json", "tuned.toml", "tune.png"


def elements(study: Study) -> list:
    """The controller elements a study sets, in the search's order."""
    return [e for g in study.problem.space for e in g.elements]


def table_rows(study: Study) -> list:
    """tune.csv as dicts: trial, each element's value, the objective, each constraint's measure, the status, the
    start and end (wall clock, s after the study's first trial was submitted), the wall time, the loop time of
    its runs and the worker."""
    rows = []
    for t in study.trials:
        r = t.report
        rel = (lambda x: None if x is None else x - study.started)
        rows.append({"trial": t.number, **{e: t.values[e] for e in elements(study)},
                     "objective": t.outcome.objective, **t.outcome.values, "status": t.outcome.status,
                     "start_s": rel(r.get("start")), "end_s": rel(r.get("end")), "wall_time_s": r.get("wall_time_s"),
                     "loop_time_s": t.outcome.loop_s, "worker": r.get("worker")})
    return rows


def _csv(rows: list) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    columns = list(rows[0]) if rows else []
    w.writerow(columns)
    for row in rows:
        w.writerow([cell(row.get(c)) for c in columns])
    return buf.getvalue()


def _trial_summary(t: Trial, margins=None) -> dict:
    o = t.outcome
    out = {"trial": t.number, "gains": dict(t.values), "objective": o.objective, "status": o.status,
           "peak_torque_Nm": o.values.get("peak_torque_Nm"),
           "peak_torque_rate_Nm_per_s": o.values.get("peak_torque_rate_Nm_per_s"),
           "robustness_objectives": {k[:-len("_objective")]: v for k, v in o.values.items() if k.endswith("_objective")},
           "peak_tracking_error_rad": o.metrics.get("peak_tracking_error_rad"),
           "rms_tracking_error_rad": o.metrics.get("rms_tracking_error_rad")}
    if margins is not None:
        out["predicted_margins"] = margins
    return out


def loop_ratio(study: Study):
    """The median over the trials that reused their worker's host of (trial wall time / the loop time of its
    runs): what a trial costs beyond its co-simulations' loops (None when no trial did)."""
    ratios = [t.report["wall_time_s"] / t.outcome.loop_s for t in study.trials
              if t.report.get("wall_time_s") and t.outcome.loop_s and not t.report.get("host_started")]
    return statistics.median(ratios) if ratios else None


def summary(study: Study, margins: dict) -> dict:
    """tune.json: the tuned window, the baseline and the best (gains, objective, peak torque and rate, the
    robustness runs' objectives, predicted margins where known), the limits, and the study's counts and speed.
    ``margins``: {trial number: predicted margins, or None}."""
    p, best = study.problem, study.best
    feasible = sum(t.outcome.feasible for t in study.trials)
    unit = UNITS[p.objective][0]
    return {"scenario": str(p.path), "plant": p.scenario.fmu("plant").fmu if _has(p, "plant") else None,
            "controller": p.spec.controller, "objective": p.objective, "objective_unit": unit,
            "window": {"start_time_s": p.window[0], "stop_time_s": p.window[1]},
            "limits": {"max_torque_Nm": study.limits.max_torque, "max_torque_rate_Nm_per_s": study.limits.max_torque_rate,
                       "robustness": list(p.spec.robustness), "robust_ratio": ROBUST_RATIO},
            "baseline": _trial_summary(study.baseline, margins.get(0)),
            "best": None if best is None else _trial_summary(best, margins.get(best.number)),
            "improvement": (study.baseline.outcome.objective / best.outcome.objective
                            if best is not None and study.baseline.outcome.objective and best.outcome.objective
                            else None),
            "trials": len(study.trials), "interrupted": study.interrupted, "feasible": feasible, "workers": study.workers, "seed": p.seed,
            "trial_timeout_s": study.timeout, "wall_time_s": study.wall_time_s,
            "trials_per_minute": 60.0 * len(study.trials) / study.wall_time_s if study.wall_time_s else None,
            "trial_over_loop_ratio": loop_ratio(study)}


def _has(problem, instance: str) -> bool:
    return any(s.name == instance for s in problem.scenario.fmus)


def _relative(path: str, out: Path) -> str:
    return os.path.relpath(Path(path).resolve(), out.resolve())


def relative_paths(doc: dict, out: Path) -> dict:
    """``doc`` (a scenario document whose FMU and input files are absolute paths) with each of them as a path
    relative to ``out``, the folder the scenario is written into; in place, and returned."""
    for table in doc["fmus"].values():
        if table["fmu"] not in BUILT_IN:
            table["fmu"] = _relative(table["fmu"], out)
    for item in doc.get("inputs", []):
        item["file"] = _relative(item["file"], out)
    return doc


def tuned_document(study: Study, out: Path) -> dict:
    """tuned.toml's data: the scenario with the best feasible gains (the baseline's when none is feasible) set
    under [fmus.<controller>.parameters], one key per element; the scenario's own stop time; every FMU and
    input file as a path relative to ``out``, where the file is written."""
    p = study.problem
    chosen = study.best or study.baseline
    return relative_paths(with_values(p.document, p.spec.controller, chosen.values), out)


def write_table(study: Study, out: Path) -> None:
    """tune.csv of ``study`` (its trials so far) into ``out``, rewritten whole."""
    out.mkdir(parents=True, exist_ok=True)
    write_file(out / CSV_NAME, _csv(table_rows(study)))


def write_outputs(study: Study, out: Path, margins: dict) -> dict:
    """Write tune.csv, tune.json, tuned.toml and tune.png into ``out``; returns tune.json's data."""
    from .plot import tune_plot

    out = Path(out)
    write_table(study, out)
    data = summary(study, margins)
    write_file(out / JSON_NAME, json.dumps(finite(data), indent=2, allow_nan=False) + "\n")
    head = (f"# {TOML_NAME}: {study.problem.path.name} with the gains of trial "
            f"{(study.best or study.baseline).number} of a study by delta-cosim tune "
            f"({study.problem.objective} objective over {study.problem.window[0]:g}-{study.problem.window[1]:g} s)\n")
    write_file(out / TOML_NAME, head + toml_text(tuned_document(study, out)))
    tune_plot(study, out / PLOT_NAME)
    return data


def finite(x):
    """``x`` with every float that is not finite as None (JSON has no inf)."""
    if isinstance(x, dict):
        return {k: finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return None if isinstance(x, float) and not math.isfinite(x) else x


def closing(study: Study, data: dict, out: Path) -> str:
    """The lines the command prints at the end: the baseline against the best, and where the files are."""
    p = study.problem
    _, shown, scale = UNITS[p.objective]
    base, best = study.baseline, study.best
    f = (lambda x, s=1.0: "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x * s:.4g}")
    lines = [f"tune: {len(study.trials)} trials on {study.workers} worker(s) in {study.wall_time_s:.1f} s "
             f"({data['trials_per_minute']:.1f} per minute), {data['feasible']} feasible",
             f"{'':28s}{'baseline (trial 0)':>20s}{'best' + (f' (trial {best.number})' if best else ''):>20s}"]
    rows = [(f"{p.objective} objective [{shown}]", "objective", scale),
            ("peak torque [N*m]", "peak_torque_Nm", 1.0), ("peak torque rate [N*m/s]", "peak_torque_rate_Nm_per_s", 1.0)]
    rows += [(f"{k} run objective [{shown}]", f"{k}_objective", scale) for k in p.spec.robustness]
    for label, key, s in rows:
        get = (lambda t: None if t is None else (t.outcome.objective if key == "objective" else t.outcome.values.get(key)))
        lines.append(f"{label:28s}{f(get(base), s):>20s}{f(get(best), s):>20s}")
    if not base.outcome.feasible:
        lines.append(f"baseline: {base.outcome.status}")
    if best is None:
        lines.append("no trial was feasible: tuned.toml keeps the scenario's own gains")
    lines.append(f"written to {out}/ ({CSV_NAME}, {JSON_NAME}, {TOML_NAME}, {PLOT_NAME})")
    return "\n".join(lines)
