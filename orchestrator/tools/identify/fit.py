"""The fit on Dask (:func:`run_fit`): ``scipy.optimize.least_squares`` (trust region reflective, within the
bounds, on parameters scaled to [0, 1] by them) on the weighted residuals of co-simulations, each candidate one
Dask task answered by a worker's host process (:mod:`orchestrator.tools.tune.task`: FMUs kept loaded from one
run to the next, a crash taking only its candidate with it).

* The Jacobian is forward differences, one column a co-simulation, the columns run side by side as tasks.
* A candidate whose run fails gives residuals that are not finite, which the trust region rejects as a step
  (it shrinks and tries closer): never the end of the fit. Only a start that fails ends it.
* Noise levels not given are estimated from the residuals of a first fit, per signal group (the rms residual,
  corrected for the degrees of freedom), and the fit is repeated with them from where it ended, until they
  settle (within 10 %, at most three passes).
* The covariance is (J^T J)^-1 s^2 at the solution, J in the parameters' own units and weighted by the noise
  levels; s^2 = 1 when every noise level was given, else the weighted residuals' variance.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ...common.errors import CosimError
from .problem import FitProblem, noise_levels
from .spec import DEFAULT_NOISE

FD_STEP = 1e-6
"""Forward-difference step on the [0, 1] scale of a parameter's bounds."""
Z95, Z99 = 1.959963984540054, 2.5758293035489004
"""Two-sided 95 % and 99 % normal quantiles."""
MAX_PASSES = 3
NOISE_FLOOR = 1e-9
"""An estimated noise level is at least this fraction of its default (a log that the model fits exactly would
otherwise weight its residuals by 1 / 0)."""
SINGULAR = 1e-14
"""J^T J (on the [0, 1] scale) is singular where its smallest eigenvalue is below this fraction of its largest:
the log does not determine the parameters along that direction, and their standard errors are infinite."""


class FitFailed(CosimError):
    """The fit cannot go on: its start point's run failed (the message says how; command line: exit status 1)."""

    def __init__(self, message: str):
        super().__init__(message, None)


@dataclass
class Fit:
    """A finished fit: the estimates (own units), their covariance, the weighted residuals at the solution,
    the noise levels (those given, else those estimated from the last pass's residuals: the covariance's s^2
    carries any difference from the levels that pass weighted by), the evaluations (co-simulations), the wall
    time (s) and least_squares' status."""

    problem: FitProblem
    values: np.ndarray
    covariance: np.ndarray
    residuals: np.ndarray
    noise: dict
    evaluations: int
    wall_time_s: float
    status: str
    passes: int
    answer: dict = None      #: the host's answer at the solution (the records the plots draw)
    validation: dict = None  #: the host's answer for the validation log's run with the estimates, if asked
    undetermined: list = field(default_factory=list)   #: estimates the log does not determine (infinite stderr)
    correlation: np.ndarray = None                     #: of the estimates (:func:`covariance_of`)


class Evaluator:
    """Candidates answered on the cluster: :meth:`many` submits one task each and waits for all."""

    def __init__(self, problem: FitProblem, client, progress=None):
        from ..tune.task import trial_task

        self.problem, self.client, self.progress, self.count = problem, client, progress, 0
        [self.fmus] = client.scatter([problem.fmus], broadcast=True)
        self.token = f"fit-{problem.fmus_key[:16]}-{os.getpid()}-{time.time_ns()}"
        self.task = trial_task

    def values(self, u) -> dict:
        return {e.name: e.unscaled(float(x)) for e, x in zip(self.problem.estimates, u)}

    def many(self, points) -> list:
        """The host's answer for each point (on the [0, 1] scale), in order; ``count`` counts the co-simulations
        (a replay candidate is one a window)."""
        from ..sweep.run import task_failure

        futures = []
        for u in points:
            runs, files = self.problem.runs(self.values(u))
            self.count += len(runs)
            futures.append(self.client.submit(self.task, self.count, runs, self.fmus, self.token, None, files,
                                              pure=False, key=f"delta-cosim-fit-{self.count}-{self.token}"))
        answers = []
        for f in futures:
            try:
                answers.append(f.result())
            except Exception as exc:
                answers.append({"status": task_failure(exc), "runs": []})
        if self.progress is not None:
            self.progress(self.count)
        return answers

    def close(self) -> None:
        from ..tune.task import close_hosts

        try:
            self.client.run(close_hosts, self.token)
        except Exception:
            pass
        close_hosts(self.token)


def _pass(evaluator: Evaluator, u0, noise: dict):
    """One least_squares from ``u0`` with the noise levels ``noise``: (its result, the answer at the solution)."""
    from scipy.optimize import least_squares

    problem, cache = evaluator.problem, {}

    def residuals(answer):
        return problem.residuals(answer, noise)

    def fun(u):
        key = np.asarray(u, float).tobytes()
        if key not in cache:
            answer = evaluator.many([u])[0]
            cache.clear()
            cache[key] = (residuals(answer), answer)
        r = cache[key][0]
        if r is None:
            if not hasattr(fun, "size"):
                raise FitFailed(_failure(cache[key][1]))
            return np.full(fun.size, np.inf)
        fun.size = len(r)
        return r

    def jac(u):
        u = np.asarray(u, float)
        r0 = fun(u)
        points, signs = [], []
        for j in range(len(u)):
            sign = 1.0 if u[j] + FD_STEP <= 1.0 else -1.0
            p = u.copy()
            p[j] += sign * FD_STEP
            points.append(p)
            signs.append(sign)
        columns = [None if r is None else (r - r0) / (sign * FD_STEP)
                   for r, sign in zip((residuals(a) for a in evaluator.many(points)), signs)]
        retry = [j for j, c in enumerate(columns) if c is None]   # a failed difference: the other side
        if retry:
            other = []
            for j in retry:
                p = u.copy()
                p[j] -= signs[j] * FD_STEP
                other.append(p)
            for j, answer in zip(retry, evaluator.many(other)):
                r = residuals(answer)
                columns[j] = np.zeros_like(r0) if r is None else (r - r0) / (-signs[j] * FD_STEP)
        return np.column_stack(columns)

    start = fun(u0)
    if not np.all(np.isfinite(start)):
        raise FitFailed("the residuals at the start values are not finite (a noise level of 0?)")
    result = least_squares(fun, u0, jac=jac, bounds=(0.0, 1.0), method="trf", x_scale=1.0, xtol=1e-10,
                           ftol=1e-12, gtol=1e-10, max_nfev=200)
    fun(result.x)
    return result, cache[np.asarray(result.x, float).tobytes()][1]


def _failure(answer: dict) -> str:
    runs = answer.get("runs", [])
    said = next((r["status"] for r in runs if r["status"] != "ok"), answer.get("status", "no answer"))
    return f"the run at the start values failed: {said}"


def _estimated_noise(problem: FitProblem, r: np.ndarray, noise: dict, n: int) -> dict:
    """Each group's noise level from the weighted residuals ``r`` (weighted by ``noise``): rms times the weight,
    with m / (m - n) for the n parameters fitted."""
    out, at, m = {}, 0, len(r)
    for key, cols in problem.groups():
        size = len(cols) * len(problem.rows())
        part = r[at:at + size] * noise[key]
        at += size
        out[key] = max(float(math.sqrt(np.mean(part ** 2) * m / max(m - n, 1))), NOISE_FLOOR * DEFAULT_NOISE[key])
    return out


def covariance_of(J: np.ndarray, s2: float, spans: np.ndarray) -> tuple:
    """(the covariance of the estimates in their own units, their correlation matrix, the indices of those the
    log does not determine). ``J``: d r / d u on the [0, 1] scale; ``spans``: HI - LO of each. A singular
    direction of J^T J (eigenvalue below :data:`SINGULAR` of the largest) gives infinite variance to every
    parameter in it; the correlations are those of the pseudo-inverse, so that two parameters the log sees only
    as their sum correlate at -1 (and get the warning) rather than not at all."""
    A = J.T @ J
    w, V = np.linalg.eigh(A)
    top = max(float(w[-1]), 0.0)
    weak = w <= SINGULAR * top if top > 0 else np.ones_like(w, dtype=bool)
    inverse = np.zeros_like(A) if weak.all() else (V[:, ~weak] / w[~weak]) @ V[:, ~weak].T
    cov = inverse * s2 * np.outer(spans, spans)
    lost = sorted({int(i) for k in np.flatnonzero(weak) for i in np.flatnonzero(np.abs(V[:, k]) > 1e-3)})
    pseudo = np.linalg.pinv(A, rcond=1e-300, hermitian=True)
    d = np.sqrt(np.clip(np.diag(pseudo), 1e-300, None))
    correlation = np.clip(pseudo / np.outer(d, d), -1.0, 1.0)
    for i in lost:
        cov[i, i] = math.inf
    return cov, correlation, lost


def run_fit(problem: FitProblem, workers=None, scheduler=None, progress=None, validation: FitProblem = None) -> Fit:
    """Fit ``problem`` on Dask (:func:`orchestrator.tools.sweep.run.dask_client`); then, with ``validation``
    (the validation log's problem, the same estimates), run its scenario with the estimates."""
    from ..sweep.run import dask_client

    t0 = time.perf_counter()
    u = np.array([e.scaled(e.start) for e in problem.estimates])
    with dask_client(workers, scheduler) as client:
        evaluator = Evaluator(problem, client, progress)
        given = all(k in problem.noise for k, _ in problem.groups())
        try:
            noise, passes = noise_levels(problem), 0
            while True:
                passes += 1
                result, answer = _pass(evaluator, u, noise)
                u, used = result.x, noise
                if given:
                    break
                noise = noise_levels(problem, _estimated_noise(problem, result.fun, used, len(u)))
                if passes >= MAX_PASSES or all(abs(noise[k] / used[k] - 1.0) < 0.1 for k, _ in problem.groups()):
                    break
            checked = None
            if validation is not None:
                other = Evaluator(validation, client)
                try:
                    checked = other.many([u])[0]
                finally:
                    other.close()
        finally:
            evaluator.close()
    m, n = result.jac.shape
    r = result.fun
    s2 = 1.0 if given else float(r @ r) / max(m - n, 1)    # r is weighted by ``used``: its variance rescales
    spans = np.array([e.high - e.low for e in problem.estimates])
    covariance, correlation, lost = covariance_of(result.jac, s2, spans)
    values = np.array([e.unscaled(x) for e, x in zip(problem.estimates, result.x)])
    return Fit(problem, values, covariance, r, noise, evaluator.count, time.perf_counter() - t0,
               result.message, passes, answer, checked, [problem.names[i] for i in lost], correlation)
