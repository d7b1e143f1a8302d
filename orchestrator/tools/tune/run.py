"""A study run and written (:func:`finish_study`): what the command and :func:`orchestrator.tune` share."""
from __future__ import annotations

from pathlib import Path

from .study import Study, run_study


def margins_of(study: Study, fmu_dir) -> dict:
    """{trial number: the margins ``analyze`` predicts for its gains (None where the plant is not ours)} of the
    baseline and the best trial."""
    from ..analyze import predicted_margins

    p, out = study.problem, {}
    for trial in (study.baseline, study.best):
        if trial is not None and trial.number not in out:
            out[trial.number] = predicted_margins(p.scenario.with_parameters(p.spec.controller, **trial.values),
                                                  fmu_dir)
    return out


def finish_study(problem, out, workers=None, scheduler=None, trial_timeout=None, fmu_dir="build/fmus",
                 progress=None) -> tuple:
    """Run the study (:func:`~orchestrator.tools.tune.study.run_study`) and, where ``out`` is given, write its
    files there (:func:`~orchestrator.tools.tune.outputs.write_outputs`); returns (the Study, tune.json's data)."""
    from .outputs import summary, write_outputs, write_table

    def step(trial, so_far):          # tune.csv as trials end: a study stopped short keeps every finished row
        if out is not None:
            write_table(so_far, Path(out))
        if progress is not None:
            progress(trial, so_far)

    study = run_study(problem, workers, scheduler, trial_timeout, step)
    margins = margins_of(study, fmu_dir)
    data = write_outputs(study, Path(out), margins) if out is not None else summary(study, margins)
    return study, data
