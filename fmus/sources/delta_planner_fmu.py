"""DeltaPlanner.fmu: joint references of the paper's planner (eqs. 23-33) as FMI outputs.

No inputs. Plans once when initialisation ends (or loads the same plan from the plan cache,
components.plan_cache, when an earlier run made it), then every output is a pure
function of time: after doStep(t, h) the outputs are the references at t + h.

The plan is fixed from then on, so the references of the steps of the size of the first
doStep, on the grid start + k h, are sampled on whole arrays a chunk at a time
(components.closed_loop.ReferenceGrid, the same floats as evaluating them one by one): such a
doStep is a look-up, and the master's read of every output returns the row. A step of another
size or off that grid evaluates the plan at its time, as before.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial

from components.closed_loop import ReferenceGrid
from components.plan_cache import cached_plan
from components.planner import LIMIT_FIELDS, PlannerSettings
from delta_fmi_support import (BlockReals, fail, finish_model_description, register_output, register_parameter,
                               register_robot_parameters, register_vector, robot_parameters, tidy_sys_path)

#: the planner's own settings (not the robot's), FMU parameter name -> description
_SETTINGS = {
    "waypoints": 'waypoints "x,y,z;x,y,z;..." in m (empty: the paper\'s star)',
    "speed": "Cartesian cruise speed v, m/s",
    "acceleration": "Cartesian blend acceleration a, m/s^2",
    "samples_per_segment": "interpolation points per segment n (integer >= 1)",
    "mode": '"cartesian" (IK of the LSPB plan) or "combined" (quintic joint spline)',
    "ends": 'spline end conditions: "rest" (1st, 2nd derivative 0) or "paper" (2nd, 3rd)',
    "feedforward": 'tau_ff: "none", "hold", "gravity" or "inverse_dynamics"',
    "path_tolerance": "largest distance of the smoothed path from the straight segments (0: use "
                      "samples_per_segment), m",
    "limits": '"check" (a plan outside the joint limits fails initialisation) or "scale" (slowed until they hold)',
    "timing": '"fixed" (LSPB, the paper\'s) or "time_optimal" (TOPP-RA under the limits; combined mode)',
    "sample_time": "the step the plan is checked against its joint limits at, s",
}
#: the outputs in value-reference order: the columns of Reference.sample
_OUTPUT_ORDER = [f"{name}[{j}]" for name in ("theta_ref", "omega_ref", "alpha_ref") for j in (1, 2, 3)] + [
    "x_ref", "y_ref", "z_ref"] + [f"tau_ff[{j}]" for j in (1, 2, 3)]
#: per-joint limits: name -> (what, unit); 1e30 and above: no limit
_LIMITS = {"max_velocity": ("velocity limit of joint", "rad/s"),
           "max_acceleration": ("acceleration limit of joint", "rad/s^2"),
           "max_jerk": ("jerk limit of joint", "rad/s^3"),
           "max_torque": ("torque limit (inverse dynamics with the payload) of joint", "N*m")}
#: what planning decided, known once initialisation ends: name -> (what, unit, PlanReport field)
_REPORT = {"plan_duration": ("time from the first waypoint to the end of the motion", "s", "plan_duration_s"),
           "time_scale": ("uniform slowing applied to meet the limits (1: none)", "1", "time_scale"),
           "path_deviation": ("largest distance of the smoothed path from the straight segments", "m",
                              "path_deviation_m"),
           "samples_per_segment_used": ("interpolation points per segment used", "", "samples_per_segment")}


class DeltaPlanner(BlockReals, Fmi2Slave):
    author = "delta-cosim"
    description = ("Delta robot trajectory planner: LSPB Cartesian segments, optionally smoothed by a quintic "
                   "joint-space spline (Cartesian and joint space combined)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        tidy_sys_path()
        defaults = PlannerSettings()
        for name, what in _SETTINGS.items():
            setattr(self, name, getattr(defaults, name))
            register_parameter(self, name, what)
        for name in LIMIT_FIELDS:
            setattr(self, name, list(getattr(defaults, name)))
            register_vector(self, name, Fmi2Causality.parameter, *_LIMITS[name])
        register_robot_parameters(self)
        self._report = None
        for name, (what, unit, key) in _REPORT.items():
            kind = Integer if key == "samples_per_segment" else Real
            self.register_variable(kind(name, causality=Fmi2Causality.calculatedParameter,
                                        variability=Fmi2Variability.fixed, initial=Fmi2Initial.calculated,
                                        description=f"{what}, {unit}" if unit else what,
                                        getter=lambda key=key: getattr(self._report, key) if self._report else 0))
        self.theta_ref = [0.0, 0.0, 0.0]
        self.omega_ref = [0.0, 0.0, 0.0]
        self.alpha_ref = [0.0, 0.0, 0.0]
        self.tau_ff = [0.0, 0.0, 0.0]
        self.x_ref = self.y_ref = self.z_ref = 0.0
        register_vector(self, "theta_ref", Fmi2Causality.output, "reference angle of joint", "rad")
        register_vector(self, "omega_ref", Fmi2Causality.output, "reference rate of joint", "rad/s")
        register_vector(self, "alpha_ref", Fmi2Causality.output, "reference acceleration of joint", "rad/s^2")
        for axis in "xyz":
            register_output(self, f"{axis}_ref", f"reference platform position {axis} in the base frame", "m")
        register_vector(self, "tau_ff", Fmi2Causality.output, "feedforward torque of joint", "N*m")
        #: every output's value reference, in the order of the rows of a ReferenceGrid
        self._outputs = [vr for vr, v in self.vars.items() if v.causality == Fmi2Causality.output]
        assert [self.vars[vr].name for vr in self._outputs] == _OUTPUT_ORDER
        self._reference = None
        self._previewed = None  # ((settings, start time), reference, report) of the plan made in initialisation mode
        self._grid = None       # the ReferenceGrid of the first doStep's size (False: the plan cannot be sampled)
        self._row = None        # the outputs as a row of the grid, after a looked-up doStep (else None)
        self._stale = False     # the output attributes lag behind _row
        self._start = self._time = 0.0

    def to_xml(self, model_options=None):
        return finish_model_description(super().to_xml(model_options or {}), {})

    def setup_experiment(self, start_time, *args):
        self._start = self._time = float(start_time)

    def _settings(self) -> PlannerSettings:
        return PlannerSettings(robot=robot_parameters(self), **{n: getattr(self, n) for n in _SETTINGS},
                               **{n: tuple(getattr(self, n)) for n in LIMIT_FIELDS})

    def get_real(self, vrs):
        """In initialisation mode the outputs are calculated from the parameters as they are then (FMI 2.0:
        initial = calculated): a master that reads them before initialisation ends gets the plan's first
        point, not zeros. A plan that cannot be made yet leaves the start values; exit says why.

        After a looked-up doStep, a read of every output in order is the grid's row itself (pythonfmu
        only reads the list it is given); any other read first brings the output attributes up to it."""
        row = self._row
        if row is not None:
            if vrs == self._outputs:
                return row
            if self._stale:
                self._sync(row)
        elif self._reference is None:
            try:
                self._preview()
            except Exception:
                pass
        return super().get_real(vrs)

    def _sync(self, row):
        self.theta_ref[:], self.omega_ref[:], self.alpha_ref[:] = row[0:3], row[3:6], row[6:9]
        self.x_ref, self.y_ref, self.z_ref = row[9:12]
        self.tau_ff[:] = row[12:15]
        self._stale = False

    def _make_plan(self):
        """(reference, report) for the parameters as they are now; the plan of an earlier read in
        initialisation mode is reused while they have not changed (planning can take seconds), and a
        plan made by an earlier run is loaded from the plan cache (components.plan_cache: the same
        floats, without planning and so without importing scipy)."""
        key = (self._settings(), self._time)
        if self._previewed is None or self._previewed[0] != key:
            self._previewed = (key, *cached_plan(key[0], self._time))
        return self._previewed[1:]

    def _preview(self):
        reference, self._report = self._make_plan()
        self._publish_from(reference, self._time)

    def exit_initialization_mode(self):
        try:
            self._reference, self._report = self._make_plan()
            self._previewed = None
            if self._report.peaks is not None:
                self.log(f"DeltaPlanner '{self.instance_name}': plan peaks (time, segment):\n"
                         f"{self._report.peaks.summary()}")
            self._publish(self._time)
        except Exception as exc:
            fail(self, "could not plan", exc, self._time)

    def _publish(self, t):
        self._publish_from(self._reference, t)

    def _publish_from(self, reference, t):
        self.theta_ref[:], self.omega_ref[:], self.alpha_ref[:], position, self.tau_ff[:] = reference.lists(t)
        self.x_ref, self.y_ref, self.z_ref = position
        self._time = t
        self._row, self._stale = None, False

    def do_step(self, current_time, step_size):
        grid = self._grid
        if grid is None:
            grid = self._grid = ReferenceGrid.of(self._reference, self._start, step_size) or False
        row = grid.row(current_time, step_size) if grid else None
        t = current_time + step_size
        if row is not None:
            self._row, self._stale, self._time = row, True, t
            return True
        try:
            self._publish(t)
        except Exception as exc:
            fail(self, "could not evaluate the plan", exc, t)
        return True

    def terminate(self):
        """The outputs stay readable (FMI 2.0 allows getting values when terminated); the sampled grid,
        a few MB, goes (pythonfmu 0.7 never releases a freed instance: what it holds stays in memory)."""
        if self._stale:
            self._sync(self._row)
        self._row, self._grid = None, None

    def _get_fmu_state(self):
        return {"time": self._time}

    def _set_fmu_state(self, state):
        self._publish(state["time"])
