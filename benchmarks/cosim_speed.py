"""Speed of the paper's star (10 s at 0.5 ms, 20,000 steps), in F: ratios that hold on any machine.

F is what a pythonfmu FMU costs when it does nothing: one setReal + doStep + getReal through
fmpy's FMU2Slave methods on a one-input, one-output slave, best of 5 x 20,000 calls. It is
measured first, in the same run as everything else, and every figure is printed in F and in
seconds. Prints, on this machine:

- the machine line (and ``python -m timeit "sum(range(10**6))"`` for scale) and F;
- the co-simulation loop of the default path (three pythonfmu FMUs) and with the native plant
  (DeltaPlantNative.fmu), in F per step, the best of ``--repeat`` runs: recording as
  `delta-cosim run` does (results.csv formatted in a second process, the metrics and the plot
  data on the fly), and bare (nothing recorded); then the time per step in each FMU's calls (a
  wrapper around the master's calls, orchestrator.cosim.timing, which adds a little of its own) and in
  the master itself; then the floor: the same loop on do-nothing pythonfmu FMUs of the same
  shapes (names, causalities, dependencies; get returns a stored list), what the FMI calls and
  the master cost without any model;
- ``delta-cosim run`` itself, in a fresh process, on both paths: its loop as metrics.json records it
  (``wall_time_s``), in F per step, against the same loop in-process; the whole process minus that loop
  (start-up, and the outputs' work left after the loop), in F; then where it goes phase by phase
  (benchmarks/startup_probe.py, best of ``--repeat`` per phase, warm plan cache), with the results
  writer's and the plots' work after the loop; and the default with the plan cache emptied before each
  run (components.plan_cache: the planner FMU plans and imports scipy, as a first run does);
- the in-process loop on components/ (no FMI);
- libcosim stepping the same three FMUs (a Jacobi master; its own process), for the same star,
  and how many times our default loop that is.

Run: python benchmarks/cosim_speed.py [--repeat N] [--fmu-dir DIR]
"""
import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

from pythonfmu import FmuBuilder  # before any FMU runs here: an FMU puts its own copy of pythonfmu on sys.path

from components.closed_loop import simulate
from components.pid import PIDGains
from components.planner import PlannerSettings
from fmus import FMU_DIR
from fmus.build import ensure_fmus
from orchestrator.cosim.master import run
from orchestrator.common.process import leave
from orchestrator.system.load import load_scenario
from orchestrator.cosim.timing import Timer

ROOT = Path(__file__).resolve().parent.parent
STEPS, H = 20000, 5e-4
TRIVIAL = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Initial


class Trivial(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial=Fmi2Initial.calculated))

    def do_step(self, t, h):
        self.y = self.u
        return True
'''
#: a do-nothing slave with the variables of another FMU (filled in by _shape_script)
SHAPE = '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial

VARIABLES = {variables!r}
NO_FEEDTHROUGH = {no_feedthrough!r}


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        kinds = dict(Real=Real, Integer=Integer, Boolean=Boolean, String=String)
        self.values = [v[4] for v in VARIABLES]
        for i, (name, kind, causality, variability, start) in enumerate(VARIABLES):
            extra = dict(initial=Fmi2Initial.calculated) if causality in ("output", "calculatedParameter") else {{}}
            if causality in ("parameter", "input"):
                extra["setter"] = lambda value, i=i: self.values.__setitem__(i, value)
            self.register_variable(kinds[kind](name, causality=Fmi2Causality[causality],
                                               variability=Fmi2Variability[variability],
                                               getter=lambda i=i: self.values[i], **extra), nested=False)
        self._outputs = [i for i, v in enumerate(VARIABLES) if v[2] == "output"]
        self._row = [0.0] * len(self._outputs)

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {{}})
        for unknown in root.find("ModelStructure").find("Outputs"):
            if VARIABLES[int(unknown.get("index")) - 1][0] in NO_FEEDTHROUGH:
                unknown.set("dependencies", "")
        return root

    def get_real(self, vrs):
        if vrs == self._outputs:
            return self._row
        return super().get_real(vrs)

    def set_real(self, vrs, values):
        pass

    def do_step(self, t, h):
        return True
'''


def _f(seconds_per_step: float, f: float) -> str:
    return f"{seconds_per_step / f:4.2f} F"


def machine_line(repeat: int) -> str:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() \
        else platform.processor()
    scale = min(timeit.repeat("sum(range(10**6))", number=20, repeat=5)) / 20
    return (f"machine: {platform.machine()}, {os.cpu_count()} cores, {cpu}, Python {platform.python_version()}; "
            f"timeit sum(range(10**6)) {scale * 1e3:.1f} ms; the star: {STEPS * H:g} s at {H * 1e3:g} ms "
            f"({STEPS} steps); best of {repeat}")


def _fmpy_slave(fmu_path, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu_path)), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def unit_f(tmp: str) -> float:
    """F, s: setReal + doStep + getReal through FMU2Slave's methods on the trivial slave, best of 5 x 20,000."""
    script = Path(tmp) / "trivial_fmu.py"
    script.write_text(TRIVIAL)
    fmu_path = FmuBuilder.build_FMU(script, dest=tmp)
    sys.modules.pop("trivial_fmu", None)
    slave, refs = _fmpy_slave(fmu_path, "trivial")
    u, y, best = [refs["u"]], [refs["y"]], float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        for k in range(STEPS):
            slave.setReal(u, [1.0])
            slave.doStep(k * H, H)
            slave.getReal(y)
        best = min(best, time.perf_counter() - t0)
    return best / STEPS


def loop(scenario, paths, repeat):
    """(best bare wall s, best recording wall s, per-FMU s/step, master s/step) of the co-simulation loop."""
    from orchestrator.tools.run_folder import recording_observers

    bare = recording = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            bare = min(bare, run(scenario, paths, observers=[]).wall_time_s)
            observers, _, _ = recording_observers(scenario, Path(tmp) / "results.csv")
            recording = min(recording, run(scenario, paths, observers=observers).wall_time_s)
    timer = Timer()
    res = run(scenario, paths, observers=[], instrument=timer.wrap)
    per_fmu = {k: v / STEPS for k, v in timer.seconds.items()}
    return bare, recording, per_fmu, (res.wall_time_s - sum(timer.seconds.values())) / STEPS


def _shape_script(fmu_path, name: str, folder: Path) -> Path:
    """A do-nothing pythonfmu slave with the variables (and output dependencies) of the FMU at fmu_path."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    variables = []
    for v in md.modelVariables:
        start = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}[v.type]
        if v.start is not None:
            start = {"Real": float, "Integer": int, "Boolean": lambda s: s in ("true", True), "String": str}[v.type](v.start)
        variables.append((v.name, v.type, v.causality, v.variability, start))
    no_feedthrough = [u.variable.name for u in md.outputs
                      if u.dependencies is not None and not any(d.causality == "input" for d in u.dependencies)]
    script = folder / f"{name.lower()}_shape.py"
    script.write_text(SHAPE.format(variables=variables, no_feedthrough=no_feedthrough, name=name))
    return script


def shapes(paths, names, tmp) -> dict:
    """{model name: path of a do-nothing FMU of its shape} for the pythonfmu FMUs ``names``."""
    out = {}
    for name in names:
        folder = Path(tmp) / f"shape_{name}"
        folder.mkdir()
        out[name] = Path(FmuBuilder.build_FMU(_shape_script(paths[name], name, folder), dest=folder))
        sys.path[:] = [p for p in sys.path if p != str(folder)]
    return out


def floor_loop(scenario, fmu_files: dict, repeat: int):
    """(best bare wall s, instrumented s/step per instance, master s/step) of the loop on the given FMU
    files (instance name -> path)."""
    for instance, path in fmu_files.items():
        scenario = scenario.with_fmu(instance, str(path))
    bare = min(run(scenario, {}, observers=[]).wall_time_s for _ in range(repeat))
    timer = Timer()
    res = run(scenario, {}, observers=[], instrument=timer.wrap)
    return bare, {k: v / STEPS for k, v in timer.seconds.items()}, (res.wall_time_s - sum(timer.seconds.values())) / STEPS


def in_process(repeat):
    settings = PlannerSettings()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(settings.robot, settings.plan(), PIDGains(), STEPS * H)
        best = min(best, time.perf_counter() - t0)
    return best


def command_runs(fmu_dir, repeat, extra=(), cold=False) -> list:
    """``delta-cosim run`` (python -m orchestrator.cli run ``extra``) in a fresh process, ``repeat`` times:
    [(wall s of the whole process, the loop's wall s as metrics.json records it)].

    ``cold``: with an empty plan cache (components.plan_cache) every time, so that the planner FMU plans,
    importing scipy, as a first run does; the rest of the cache (the FMU extractions) is warm: a private
    cache folder, warmed by one untimed run, whose plans/ is removed before each timed one."""
    runs = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "DELTA_COSIM_CACHE": cache} if cold else None
        for i in range(repeat + int(cold)):
            if cold:
                shutil.rmtree(Path(cache) / "plans", ignore_errors=True)
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                out = subprocess.run([sys.executable, "-m", "orchestrator.cli", "run", "--out", str(Path(tmp) / "o"),
                                      "--fmu-dir", fmu_dir, *extra], capture_output=True, text=True, env=env)
                whole = time.perf_counter() - t0
                if out.returncode != 0:
                    raise SystemExit(f"delta-cosim run failed:\n{out.stderr[-2000:]}")
                loop = json.loads((Path(tmp) / "o" / "metrics.json").read_text())["wall_time_s"]
            if not (cold and i == 0):
                runs.append((whole, loop))
    return runs


def whole_cli(fmu_dir, repeat, cold=False):
    """Best wall time (s) of ``delta-cosim run`` in a fresh process (:func:`command_runs`)."""
    return min(whole for whole, _ in command_runs(fmu_dir, repeat, cold=cold))


def startup_phases(fmu_dir, repeat, extra=()) -> dict:
    """The phases of `delta-cosim run` ``extra`` in a fresh process (benchmarks/startup_probe.py), s, best of
    ``repeat``."""
    best = {}
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            spawn = time.time()
            out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "startup_probe.py"), str(Path(tmp) / "o"),
                                  fmu_dir, repr(spawn), *extra], capture_output=True, text=True)
            total = time.time() - spawn
        line = [s for s in out.stdout.splitlines() if s.startswith("PHASES ")]
        if out.returncode != 0 or not line:
            raise SystemExit(f"the start-up probe failed:\n{out.stderr[-2000:]}")
        phases = json.loads(line[-1][7:])
        phases["exit"] = total - phases.pop("end")
        phases["total"] = total
        for key, value in phases.items():
            best[key] = min(best.get(key, float("inf")), value)
    return best


def libcosim(paths):
    """(wall s of its whole process, wall s of its stepping loop) or None when libcosimpy is missing."""
    script = ROOT / "tests" / "fmus" / "libcosim_star.py"
    try:
        import libcosimpy  # noqa: F401
    except ImportError:
        return None
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(script), str(paths["DeltaPlanner"]), str(paths["DeltaController"]),
                          str(paths["DeltaPlant"]), str(H), str(STEPS * H)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    result = json.loads([s for s in out.stdout.splitlines() if s.startswith("RESULT ")][-1][7:])
    return wall, result["loop_wall_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="runs per loop figure; the best is printed")
    ap.add_argument("--fmu-dir", default=FMU_DIR)
    args = ap.parse_args()
    paths = ensure_fmus(args.fmu_dir, ("DeltaPlanner", "DeltaController", "DeltaPlant", "DeltaPlantNative"))
    fmu_dir = str(Path(args.fmu_dir).resolve())
    print(machine_line(args.repeat), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        f = unit_f(tmp)
        print(f"F = {f * 1e6:.2f} us: setReal + doStep + getReal through fmpy's FMU2Slave methods, do-nothing "
              f"pythonfmu FMU (1 in, 1 out), best of 5 x {STEPS}", flush=True)
        shaped = shapes(paths, ("DeltaPlanner", "DeltaController", "DeltaPlant"), tmp)
        star = load_scenario()
        recorded, bares = {}, {}
        for label, plant, goal in (("default path (3 pythonfmu FMUs)", "DeltaPlant", 7.0),
                                   ("native plant (DeltaPlantNative.fmu)", "DeltaPlantNative", 3.5)):
            scenario = star.with_fmu("plant", str(paths[plant]))
            bare, recording, per_fmu, master = loop(scenario, paths, args.repeat)
            recorded[plant], bares[plant] = recording, bare
            print(f"{label:<36} {_f(recording / STEPS, f)} per step recording as delta-cosim run does (goal <= "
                  f"{goal:g} F; {recording / STEPS * 1e6:.1f} us, {recording:.2f} s, real-time factor "
                  f"{STEPS * H / recording:.1f}x); bare {_f(bare / STEPS, f)} ({bare:.2f} s)", flush=True)
            split = dict(per_fmu, master=master)
            print("    instrumented, per step: " + ", ".join(f"{k} {_f(v, f)} ({v * 1e6:.1f} us)" for k, v in split.items()))
            if plant == "DeltaPlant":
                empty, empty_split, empty_master = floor_loop(scenario, {
                    "planner": shaped["DeltaPlanner"], "controller": shaped["DeltaController"],
                    "plant": shaped["DeltaPlant"]}, args.repeat)
                print(f"    floor, do-nothing FMUs of the same shapes: {_f(empty / STEPS, f)} per step "
                      f"({empty / STEPS * 1e6:.1f} us); instrumented: "
                      + ", ".join(f"{k} {_f(v, f)}" for k, v in dict(empty_split, master=empty_master).items()),
                      flush=True)
            else:   # a do-nothing controller would let the real plant fall: its own calls are the plant's floor
                native = empty_split["planner"] + empty_split["controller"] + per_fmu["plant"] + empty_master
                print(f"    floor, do-nothing planner and controller (instrumented above) + the native plant's calls "
                      f"+ the master: {_f(native, f)} per step", flush=True)
    print(f"delta-cosim run itself, a fresh process each time, best of {args.repeat}; the loop is what metrics.json "
          f"records (wall_time_s: instantiation to the last step, the outputs' work during it included):", flush=True)
    parts = [("interpreter", "interpreter start"), ("imports", "imports (command line, build check, master with "
                                                                "numpy and fmpy)"),
             ("freshness", "FMUs' freshness check"), ("recording_setup", "recording set-up (planner settings, "
                                                                          "observers)"),
             ("open", "FMU files read"), ("instantiate", "FMUs instantiated (their imports)"),
             ("extraction", "of which extraction"), ("initialise", "initialisation (the plan)"),
             ("loop", "loop"), ("results_tail", "results.csv's writer after the loop"),
             ("plots", "5 PNGs after the loop"), ("other", "scenario, metrics.json, summary"), ("exit", "exit")]
    whole_default = None
    for label, plant, goal, extra in (("default path", "DeltaPlant", 7.0, ()),
                                      ("native plant", "DeltaPlantNative", 3.0, ("--plant", "DeltaPlantNative"))):
        runs = command_runs(fmu_dir, args.repeat, extra)
        in_loop, whole = min(l for _, l in runs), min(w for w, _ in runs)
        rest = min(w - l for w, l in runs)
        whole_default = whole if whole_default is None else whole_default
        versus = (f"; {in_loop / recorded[plant] - 1:+.0%} on the same loop in-process (goal within +10 %)"
                  if plant == "DeltaPlant" else "")
        print(f"  {label:<14} loop {_f(in_loop / STEPS, f)} per step (goal <= {goal:g} F; {in_loop:.2f} s{versus}); whole "
              f"process {whole:.2f} s; whole minus its loop {rest:.2f} s = {rest / f:,.0f} F (goal <= 60,000 F)",
              flush=True)
        phases = startup_phases(fmu_dir, args.repeat, extra)
        print(f"    phases, best of {args.repeat} each (benchmarks/startup_probe.py): "
              + ", ".join(f"{text} {phases[key] * 1e3:.0f} ms = {phases[key] / f:,.0f} F" for key, text in parts)
              + f"; total {phases['total']:.2f} s", flush=True)
    cold = whole_cli(fmu_dir, args.repeat, cold=True)
    print(f"{'  the default, plan cache emptied':<36} {cold:5.2f} s = {cold / f:,.0f} F: the planner FMU plans and "
          f"imports scipy, as a first run does ({cold - whole_default:+.2f} s)")
    wall = in_process(args.repeat)
    print(f"{'in-process loop on components/':<36} {_f(wall / STEPS, f)} per step ({wall:.2f} s, real-time factor "
          f"{STEPS * H / wall:.1f}x)")
    peer = libcosim(paths)
    if peer is None:
        print("libcosim: libcosimpy is not installed")
    else:
        whole, stepping = peer
        print(f"{'libcosim, the same three FMUs':<36} {_f(stepping / STEPS, f)} per step ({stepping:.2f} s): "
              f"{stepping / bares['DeltaPlant']:.1f}x our default loop bare, {stepping / recorded['DeltaPlant']:.1f}x "
              f"recording; whole process {whole:.2f} s")


if __name__ == "__main__":
    main()
    leave(0)
