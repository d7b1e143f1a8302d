"""A fit run and written (:func:`finish_fit`): what the command and :func:`orchestrator.identify` share."""
from __future__ import annotations

from pathlib import Path

from .fit import Fit, run_fit
from .problem import prepare_fit


def prepare_validation(problem, validate, validate_scenario, plant=None, plant_interface=None, fmu_dir="build/fmus",
                       scheme=None):
    """The validation log's problem: its scenario (``validate_scenario``, else the fit's) run closed-loop with the
    fit's estimates (their names and bounds), compared on the measured angles and the torques; under ``scheme``
    where given, as the fit."""
    if validate is None:
        return None
    estimates = {e.name: (e.low, e.high) for e in problem.estimates}
    return prepare_fit(validate, validate_scenario or problem.path, plant=plant, plant_interface=plant_interface,
                       estimate=estimates, method="closed_loop", noise=problem.noise, fmu_dir=fmu_dir, scheme=scheme)


def validation_summary(fit: Fit, validation) -> dict:
    """identify.json's ``validation`` (before its nrmse_max): the log, the scenario and the NRMSE per signal; or
    the failure of its run."""
    from .signals import nrmse, simulated

    if validation is None:
        return None
    answer = fit.validation
    if validation.residuals(answer, {"measured": 1.0, "torque": 1.0}) is None:
        runs = answer.get("runs", [])
        said = next((r["status"] for r in runs if r["status"] != "ok"), answer.get("status", "no answer"))
        return {"log": str(validation.log.path), "scenario": str(validation.path), "status": f"failed: {said}",
                "nrmse": {"run": float("inf")}}
    columns = [c for _, cols in validation.groups() for c in cols]
    return {"log": str(validation.log.path), "scenario": str(validation.path), "status": "ok",
            "nrmse": nrmse(simulated(answer, columns), validation.log, validation.rows())}


def finish_fit(problem, out, workers=None, scheduler=None, validation=None, progress=None) -> tuple:
    """Run the fit (:func:`~orchestrator.tools.identify.fit.run_fit`) and, where ``out`` is given, write its files
    there; returns (the Fit, identify.json's data)."""
    from .outputs import summary, write_outputs

    fit = run_fit(problem, workers, scheduler, progress, validation)
    checked = validation_summary(fit, validation)
    if out is None:
        return fit, summary(fit, checked)
    ok = checked is not None and checked["status"] == "ok"
    return fit, write_outputs(fit, Path(out), checked, fit.validation if ok else None, validation if ok else None)
