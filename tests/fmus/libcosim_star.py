"""The paper's star with our three FMUs wired in libcosim (a Jacobi master), as star.toml wires them.

Usage: python libcosim_star.py PLANNER.fmu CONTROLLER.fmu PLANT.fmu STEP_S STOP_S
Prints the peak tracking error per joint (rad) and the stepping loop's wall time (s, with the
observer reads that compute the error) as JSON. The plant starts at rest at the plan's
first point (star.toml's [[initial]] link, computed here). Run in its own process so that
libcosim's copies of the FMU libraries never meet fmpy's.
"""
import json
import sys
import time

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from components.planner import PlannerSettings

V3 = lambda name: [f"{name}[{i}]" for i in (1, 2, 3)]  # noqa: E731


def main(planner, controller, plant, step, stop):
    step_ns, steps = int(round(float(step) * 1e9)), int(round(float(stop) / float(step)))
    ex = CosimExecution.from_step_size(step_ns)
    idx = {name: ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name=name))
           for name, path in (("planner", planner), ("controller", controller), ("plant", plant))}
    ref = {name: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for name, i in idx.items()}
    theta0 = PlannerSettings().plan()(0.0).theta
    for name, value in zip(V3("theta0"), theta0):
        ex.real_initial_value(idx["plant"], ref["plant"][name], float(value))
    ex.real_initial_value(idx["controller"], ref["controller"]["sample_time"], float(step))
    for src, dst in (("planner.theta_ref", "controller.theta_ref"), ("planner.tau_ff", "controller.tau_ff"),
                     ("plant.theta", "controller.theta"), ("controller.tau", "plant.tau")):
        (a, va), (b, vb) = src.split("."), dst.split(".")
        for x, y in zip(V3(va), V3(vb)):
            ex.connect_real_variables(idx[a], ref[a][x], idx[b], ref[b][y])
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    peak = [0.0, 0.0, 0.0]
    t0 = time.perf_counter()
    for _ in range(steps):
        if not ex.step(1):
            raise SystemExit("libcosim step failed")
        r = observer.last_real_values(idx["planner"], [ref["planner"][n] for n in V3("theta_ref")])
        m = observer.last_real_values(idx["plant"], [ref["plant"][n] for n in V3("theta")])
        peak = [max(p, abs(a - b)) for p, a, b in zip(peak, r, m)]
    print("RESULT " + json.dumps({"peak_tracking_error_rad": peak, "loop_wall_s": time.perf_counter() - t0}),
          flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
