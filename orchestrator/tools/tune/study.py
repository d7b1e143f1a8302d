"""The study on Dask (:func:`run_study`): optuna's TPE sampler asks for gains, each trial is one Dask task
(:func:`~orchestrator.tools.tune.task.trial_task`), and its outcome (:func:`~orchestrator.tools.tune.trial.evaluate`)
is told back, with its constraints, as trials end.

* Trial 0 is the scenario's own gains, the baseline, run first and alone: its peak torque sets the default
  ``max_torque`` (1.5x), its wall time the default time-out of a trial (20x). A baseline whose nominal run
  failed sets neither: then no torque limit applies unless given, and the time-out is 20x the wall time of
  the first trial whose nominal run completed (none until then).
* Then as many trials are in flight as the cluster has worker threads; the sampler's ``constant_liar`` keeps
  trials asked while others run from all landing in one place. With one worker a trial is asked only once the
  one before it is told, so a fixed seed repeats the sequence exactly.
* Ctrl-C ends the study, not what it found: the trials that finished are returned (``Study.interrupted``) and
  written as any study's, the running ones ended.
* A trial that breaks a constraint is told with its violations (optuna's constrained TPE, ``constraints_func``);
  one whose nominal run failed is told as infinitely bad. Neither ends the study.
"""
from __future__ import annotations

import math
import os
import time
import warnings
from dataclasses import dataclass

from .problem import Problem
from .task import trial_task
from .trial import Limits, Outcome, evaluate, trial_runs

BASELINE_TORQUE_FACTOR = 1.5
"""``max_torque`` by default: this many times the baseline run's peak torque (N*m)."""
TIMEOUT_FACTOR = 20.0
"""A trial's time-out by default: this many times the baseline's wall time."""


@dataclass
class Trial:
    """A finished trial: its number, the controller values it set ({element: value}), its :class:`Outcome` and
    the task's report (start, end, wall time, worker)."""

    number: int
    values: dict
    outcome: Outcome
    report: dict


@dataclass
class Study:
    """A finished study: its trials by number, the limits applied, its time-out, workers and wall time (s)."""

    problem: Problem
    trials: list
    limits: Limits
    timeout: float
    workers: int
    wall_time_s: float
    started: float             #: wall clock (s since the epoch) when the first trial was submitted
    interrupted: bool = False  #: Ctrl-C ended it: ``trials`` holds those that finished before

    @property
    def baseline(self) -> Trial:
        return self.trials[0]

    @property
    def best(self):
        """The feasible trial with the lowest objective (the first of equals), or None if none is feasible."""
        feasible = [t for t in self.trials if t.outcome.feasible]
        return min(feasible, key=lambda t: (t.outcome.objective, t.number)) if feasible else None


def _sampler(seed):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")       # multivariate, constant_liar and constraints_func are "experimental"
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True,
                                          constraints_func=lambda trial: trial.user_attrs["violations"])


def _tell(study, asked, outcome: Outcome) -> None:
    if asked is None:
        return
    asked.set_user_attr("violations", list(outcome.violations))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        study.tell(asked, math.inf if outcome.objective is None else outcome.objective)


def run_study(problem: Problem, workers=None, scheduler=None, trial_timeout=None, progress=None) -> Study:
    """Run the study's ``problem.trials`` trials on Dask (:func:`orchestrator.tools.sweep.run.dask_client`:
    ``scheduler`` or a LocalCluster of ``workers``); ``trial_timeout`` s (None: 20x the baseline's wall time);
    ``progress(trial, study)`` is called as each trial ends, with the study so far."""
    import optuna
    from distributed import as_completed

    from ..sweep.run import dask_client, task_failure
    from .task import close_hosts

    spec = problem.spec
    distributions = {g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=g.log)
                     for g in problem.space}
    study = optuna.create_study(direction="minimize", sampler=_sampler(problem.seed))
    limits = Limits(spec.max_torque, spec.max_torque_rate)
    done, t0, interrupted, timeout = [], time.perf_counter(), False, trial_timeout
    with dask_client(workers, scheduler) as client:
        slots = max(sum(client.nthreads().values()), 1)
        [fmus] = client.scatter([problem.fmus], broadcast=True)
        started = time.time()

        token = f"{problem.fmus_key[:16]}-{os.getpid()}-{time.time_ns()}"    # this study's hosts

        def submit(number, asked, values, timeout):
            runs = trial_runs(problem.shipped, spec.controller, values, spec.robustness, problem.stop_time)
            future = client.submit(trial_task, number, runs, fmus, token, timeout, pure=False,
                                   key=f"delta-cosim-trial-{number}-{os.getpid()}-{time.time_ns()}")
            return future, (number, asked, values)

        def answer_of(future) -> dict:
            try:
                return future.result()
            except Exception as exc:   # the task itself failed (its worker died, or lacks our package)
                return {"status": task_failure(exc), "runs": [], "start": None, "end": None, "wall_time_s": None}

        def finish(number, asked, values, answer, limits):
            nonlocal timeout
            outcome = evaluate(answer, problem.objective, spec.robustness, limits)
            if timeout is None and outcome.objective is not None and answer.get("wall_time_s"):
                timeout = TIMEOUT_FACTOR * answer["wall_time_s"]     # the first trial whose nominal run completed
            _tell(study, asked, outcome)
            trial = Trial(number, values, outcome, answer)
            done.append(trial)
            if progress is not None:
                progress(trial, Study(problem, sorted(done, key=lambda t: t.number), limits, timeout, slots,
                                      time.perf_counter() - t0, started))

        try:
            baseline = problem.baseline_params()
            if baseline is not None:
                study.enqueue_trial(baseline)
            asked = study.ask(distributions) if baseline is not None else None
            future, (_, _, values) = submit(0, asked, problem.baseline_values(), trial_timeout)
            answer = answer_of(future)
            first = evaluate(answer, problem.objective, spec.robustness, Limits(None, None))
            if spec.max_torque is None and first.values["peak_torque_Nm"] is not None:
                limits = Limits(BASELINE_TORQUE_FACTOR * first.values["peak_torque_Nm"], spec.max_torque_rate)
            finish(0, asked, values, answer, limits)
            pending, number = as_completed(), 1
            meta = {}

            def top_up():
                nonlocal number
                while number < problem.trials and len(meta) < slots:
                    asked = study.ask(distributions)
                    future, info = submit(number, asked, problem.values_of(asked.params), timeout)
                    meta[future.key] = info
                    pending.add(future)
                    number += 1

            top_up()
            for future in pending:
                number_, asked, values = meta.pop(future.key)
                finish(number_, asked, values, answer_of(future), limits)
                top_up()
        except KeyboardInterrupt:     # the trials finished so far are kept; the running ones are ended
            interrupted = True
        finally:
            try:
                client.run(close_hosts, token, interrupted)
            except BaseException:   # a worker gone: its hosts went with it (they leave with their parent)
                pass
            close_hosts(token, interrupted)
    done.sort(key=lambda t: t.number)
    if not done:
        raise KeyboardInterrupt
    return Study(problem, done, limits, timeout, slots, time.perf_counter() - t0, started, interrupted)
