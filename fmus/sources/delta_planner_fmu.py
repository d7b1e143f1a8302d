"""DeltaPlanner.fmu: joint references of the paper's planner (eqs. 23-33) as FMI outputs.

No inputs. Plans once when initialisation ends, then every output is a pure
function of time: after doStep(t, h) the outputs are the references at t + h.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave

from components.planner import PlannerSettings
from delta_fmi_support import (BlockReals, fail, finish_model_description, register_output, register_parameter,
                               register_robot_parameters, register_vector, robot_parameters)

#: the planner's own settings (not the robot's), FMU parameter name -> description
_SETTINGS = {
    "waypoints": 'waypoints "x,y,z;x,y,z;..." in m (empty: the paper\'s star)',
    "speed": "Cartesian cruise speed v, m/s",
    "acceleration": "Cartesian blend acceleration a, m/s^2",
    "samples_per_segment": "interpolation points per segment n (integer >= 1)",
    "mode": '"cartesian" (IK of the LSPB plan) or "combined" (quintic joint spline)',
    "ends": 'spline end conditions: "rest" (1st, 2nd derivative 0) or "paper" (2nd, 3rd)',
    "feedforward": 'tau_ff: "none", "hold", "gravity" or "inverse_dynamics"',
}


class DeltaPlanner(BlockReals, Fmi2Slave):
    author = "delta-cosim"
    description = ("Delta robot trajectory planner: LSPB Cartesian segments, optionally smoothed by a quintic "
                   "joint-space spline (Cartesian and joint space combined)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = PlannerSettings()
        for name, what in _SETTINGS.items():
            setattr(self, name, getattr(defaults, name))
            register_parameter(self, name, what)
        register_robot_parameters(self)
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
        self._reference = None
        self._time = 0.0

    def to_xml(self, model_options=None):
        return finish_model_description(super().to_xml(model_options or {}), {})

    def setup_experiment(self, start_time, *args):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            settings = PlannerSettings(robot=robot_parameters(self), **{n: getattr(self, n) for n in _SETTINGS})
            self._reference = settings.plan(self._time)
            self._publish(self._time)
        except Exception as exc:
            fail(self, "could not plan", exc, self._time)

    def _publish(self, t):
        ref = self._reference(t)
        self.theta_ref[:] = ref.theta.tolist()
        self.omega_ref[:] = ref.omega.tolist()
        self.alpha_ref[:] = ref.alpha.tolist()
        self.tau_ff[:] = ref.tau_ff.tolist()
        self.x_ref, self.y_ref, self.z_ref = (float(v) for v in ref.position)
        self._time = t

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        try:
            self._publish(t)
        except Exception as exc:
            fail(self, "could not evaluate the plan", exc, t)
        return True

    def _get_fmu_state(self):
        return {"time": self._time}

    def _set_fmu_state(self, state):
        self._publish(state["time"])
