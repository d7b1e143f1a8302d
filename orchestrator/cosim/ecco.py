"""OSP's ``ecco`` algorithm: adaptive communication steps from energy conservation over power bonds (Sadjina et
al., "Energy conservation-based co-simulation", Engineering with Computers 33, 2017), as libcosim's
``ecco_algorithm`` runs it (libcosim 0.11, ``src/cosim/algorithm/ecco_algorithm.cpp``):

* Jacobi: at each communication point every output is read, then every input set; then every simulator steps
  over [t, t + h] with the same h (their own step sizes are ignored);
* time is kept in whole nanoseconds, as libcosim keeps it: a step size in s becomes ns by truncation, and the FMUs
  are given t = t_ns / 1e9 and h = (t + h)_ns / 1e9 - t_ns / 1e9 (libcosim's ``to_double_duration``);
* after each step from the second on, each bond's residual power r = |input_a * output_a - input_b * output_b|
  (W), the values as the FMUs give them right after the step; with dt the step just taken, the error estimate is
  e = sqrt(mean over bonds of (r dt / (abs_tolerance + rel_tolerance * max(r) dt))^2), and, unless e or the
  previous e (1 before the first) is 0, the next step is
  h = clamp(clamp(safety_factor * e^-(i_gain + p_gain) * e_prev^p_gain, min_change_rate, max_change_rate) * dt,
  min_step_size, max_step_size), truncated to ns first; no step is rejected;
* the run ends at the first point t with stop - t < 0.01 h (h the last step): the last step is not clipped, so
  the run may end past the stop time (libcosim's ``execution::simulate_until``);
* unlike libcosim, an FMU that declares it cannot vary its communication step is refused.

:class:`Ecco` holds that for :func:`orchestrator.cosim.master.run`: the points (:meth:`Ecco.points`), what steps the
FMUs (:meth:`Ecco.steppers`) and the report metrics.json gets (:meth:`Ecco.report`).
"""
from __future__ import annotations

import math

from ..system.ecco_settings import NS, to_ns
from ..system.scenario import ScenarioError


def to_seconds(ns: int) -> float:
    """A time in whole ns as libcosim's ``to_double_time_point`` gives it, in s."""
    return ns / NS


class Ecco:
    """The steps of one ecco run (module docstring), over the bonds ``scenario.bonds`` of the loaded ``fmus``."""

    def __init__(self, settings, bonds: dict, fmus: dict, start: float, stop: float):
        self.settings = settings
        self.t_ns, self.stop_ns = to_ns(start), to_ns(stop)
        self.start_ns = self.t_ns
        self.h_ns, self.last_ns = to_ns(settings.step_size), None
        self.min_ns, self.max_ns = to_ns(settings.min_step_size), to_ns(settings.max_step_size)
        self.steps, self.previous_error, self.taken = 0, 1.0, []
        self.energy = {name: 0.0 for name in bonds}       # J: the residual energy of each bond, summed
        self.bonds, self.fmus, self.readers = bonds, fmus, []
        for name, fmu in fmus.items():
            if fmu.interface == "co_simulation" and not fmu.capability("canHandleVariableCommunicationStepSize"):
                raise ScenarioError(f"FMU '{name}' ({fmu.path.name}) cannot vary its communication step "
                                    f"(canHandleVariableCommunicationStepSize is false); the ecco algorithm varies "
                                    f"it every step")

    # --- the points and the steps ------------------------------------------------------------------------
    def points(self):
        """(k, t in s, whether it is the last point) of every communication point, as the steps go."""
        k = 0
        while True:
            final = self.done()
            yield k, to_seconds(self.t_ns), final
            if final:
                return
            k += 1

    def done(self) -> bool:
        """Whether this point ends the run: the stop time reached or less than 1 % of the last step ahead."""
        return self.last_ns is not None and self.stop_ns - self.t_ns < 0.01 * self.last_ns

    def dt(self) -> float:
        """The step about to be taken (s), as the FMUs are given it."""
        return to_seconds(self.t_ns + self.h_ns) - to_seconds(self.t_ns)

    def steppers(self, members) -> list:
        """[(do_step, step, ratio)] for the master's loop: each FMU stepped over [t, t + h] with this step's h, then
        the step size adjusted (:meth:`stepped`). Called once the FMUs are initialised (it binds the bonds' readers)."""
        for name, ends in self.bonds.items():
            self.readers.append((name, [self.fmus[i].reader([v]) for i, v in (end.split(".", 1) for end in ends)]))
        out = [(lambda t, _step, f=m.fmu.do_step: f(t, self.dt()), None, 1) for m in members]
        return out + [(lambda t, _step: self.stepped(), None, 1)]

    def stepped(self) -> None:
        """After every FMU stepped: the time moves on by the step taken, and from the second step on the next step
        size comes from the bonds' residual power."""
        dt, h_ns = self.dt(), self.h_ns
        self.steps += 1
        self.taken.append(h_ns)
        residuals = [abs(a()[0] * b()[0] - c()[0] * d()[0]) for _, (a, b, c, d) in self.readers]
        for (name, _), r in zip(self.readers, residuals):
            self.energy[name] += r * dt
        if self.steps >= 2:
            self.h_ns = self._next(residuals, dt, h_ns)
        self.t_ns += h_ns
        self.last_ns = h_ns

    def _next(self, residuals: list, dt: float, h_ns: int) -> int:
        """libcosim's ``ecco_algorithm::adjust_step_size``."""
        s = self.settings
        level = max(residuals) * dt
        mean_square = sum((r * dt / (s.abs_tolerance + s.rel_tolerance * level)) ** 2 for r in residuals)
        error = math.sqrt(mean_square / len(residuals))
        if self.previous_error == 0 or error == 0:
            self.previous_error = error
            return h_ns
        gain = s.safety_factor * error ** (-s.i_gain - s.p_gain) * self.previous_error ** s.p_gain
        gain = min(max(gain, s.min_change_rate), s.max_change_rate)
        self.previous_error = error
        return min(max(to_ns(gain * dt), self.min_ns), self.max_ns)

    # --- what metrics.json says -----------------------------------------------------------------------------
    def progress(self, progress):
        """``progress(k, n)`` told the share of the simulated time done, in thousandths."""
        span = max(1, self.stop_ns - self.start_ns)
        return lambda k, n: progress(1000 if self.done() else min(999, (self.t_ns - self.start_ns) * 1000 // span),
                                     1000)

    def report(self) -> dict:
        """The steps taken (count, smallest, largest, s), where the run ended (s) and each bond's residual energy
        (J, the sum of |P_a - P_b| times each step)."""
        sizes = [h / NS for h in self.taken]
        return {"algorithm": "ecco", "steps": len(sizes), "min_step_size_s": min(sizes, default=None),
                "max_step_size_s": max(sizes, default=None), "end_time_s": to_seconds(self.t_ns),
                "residual_energy_J": dict(self.energy)}
