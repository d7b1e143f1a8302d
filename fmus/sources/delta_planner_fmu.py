"""DeltaPlanner.fmu: joint references of the paper's planner (eqs. 23-33) as FMI outputs.

No inputs. Plans once when initialisation ends, then every output is a pure
function of time: after doStep(t, h) the outputs are the references at t + h.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave

from components.cartesian import CartesianPlan, parse_waypoints
from components.closed_loop import Reference
from components.joint_spline import JointPlan
from delta_fmi_support import (fail, finish_model_description, register_output, register_parameter,
                               register_robot_parameters, register_vector, robot_parameters)


class DeltaPlanner(Fmi2Slave):
    author = "delta-cosim"
    description = ("Delta robot trajectory planner: LSPB Cartesian segments, optionally smoothed by a quintic "
                   "joint-space spline (Cartesian and joint space combined)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.waypoints = ""
        self.speed = 0.08
        self.acceleration = 1.0
        self.samples_per_segment = 10
        self.mode = "combined"
        self.ends = "rest"
        self.feedforward = "hold"
        register_parameter(self, "waypoints", 'waypoints "x,y,z;x,y,z;..." in m (empty: the paper\'s star)')
        register_parameter(self, "speed", "Cartesian cruise speed v", "m/s")
        register_parameter(self, "acceleration", "Cartesian blend acceleration a", "m/s^2")
        register_parameter(self, "samples_per_segment", "interpolation points per segment n (integer >= 1)")
        register_parameter(self, "mode", '"cartesian" (IK of the LSPB plan) or "combined" (quintic joint spline)')
        register_parameter(self, "ends", 'spline end conditions: "rest" (1st, 2nd derivative 0) or "paper" (2nd, 3rd)')
        register_parameter(self, "feedforward", 'tau_ff: "none", "hold", "gravity" or "inverse_dynamics"')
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
            params = robot_parameters(self)
            plan = CartesianPlan.plan(parse_waypoints(self.waypoints), float(self.speed),
                                      float(self.acceleration), t_start=self._time)
            joint = None
            if self.mode == "combined":
                joint = JointPlan.from_cartesian(params, plan, int(self.samples_per_segment), self.ends)
            else:
                plan.interpolation_points(int(self.samples_per_segment))  # validates n
                from components.joint_spline import ik_samples
                ik_samples(params, plan.waypoints)                       # every waypoint reachable
            self._reference = Reference(params, plan, joint, self.mode, self.feedforward)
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
