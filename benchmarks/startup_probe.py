"""`delta-cosim run` in this fresh process, timed phase by phase (benchmarks/cosim_speed.py runs it).

Usage: python benchmarks/startup_probe.py OUT_DIR FMU_DIR SPAWN_TIME [RUN ARGUMENTS...]

SPAWN_TIME is the parent's time.time() just before it started this process; what follows it is passed
to ``run`` (``--plant DeltaPlantNative``). Prints one line,
``PHASES {json}``, in seconds:

- ``interpreter``: from the spawn to this script's first line;
- ``imports``: the modules the run imports of its own (the command line, the build check, the
  master and the FMU wrapper with numpy and fmpy, the plots module without matplotlib);
- then what the run calls, wrapped here around the functions it looks up at call time: the
  FMUs' freshness check (fmus.build.ensure_fmus), the recording set-up
  (orchestrator.tools.run_folder.recording_observers), opening the FMU files (orchestrator.cosim.master.open_fmu),
  instantiating them (FmuBase.instantiate: the extraction, orchestrator.fmi.files.extraction_folder, the library
  and the slave's own imports), initialisation (orchestrator.cosim.master.initialise minus those),
  the loop (the rest of orchestrator.cosim.master.run), the results writer's tail (what is left to wait for
  of the process writing results.csv once the loop ends: ResultsWriter.finish), the plots (what is left to wait for of the
  process drawing them, orchestrator.outputs.plot_process.PlotProcess.run_plots, which draws them here where
  there is no such process) and the rest of the command (scenario, metrics.json, summary);
- ``end``: from the spawn to the last line, before the process leaves (as the command line does).
"""
import time

ENTRY = time.time()

import json  # noqa: E402
import sys  # noqa: E402

from orchestrator.outputs import plot_launch  # noqa: E402

plot_launch.start_early()     # as the command line's entry does, before its imports
T0 = time.perf_counter()
import fmus.build  # noqa: E402
import orchestrator.cli as cli  # noqa: E402
import orchestrator.tools.run_folder as run_folder  # noqa: E402
import orchestrator.fmi.base  # noqa: E402
import orchestrator.fmi.files  # noqa: E402
import orchestrator.cosim.master  # noqa: E402
import orchestrator.outputs.plot_process  # noqa: E402
import orchestrator.outputs.results_writer  # noqa: E402

IMPORT = time.perf_counter() - T0


def main(out_dir, fmu_dir, spawn, extra=()):
    spent = dict.fromkeys(("freshness", "recording_setup", "open", "instantiate", "extraction", "initialise", "run",
                           "plots", "results_tail"), 0.0)

    def wrap(owner, name, key):
        inner = getattr(owner, name)

        def timed(*args, **kwargs):
            c0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - c0
        setattr(owner, name, timed)

    # the plots: drawn by a second process (PlotProcess.run_plots waits for it), or here (run_plots)
    plots = orchestrator.outputs.plot_process.PlotProcess
    for owner, name, key in ((fmus.build, "ensure_fmus", "freshness"), (run_folder, "recording_observers", "recording_setup"),
                             (orchestrator.cosim.master, "open_fmu", "open"), (orchestrator.fmi.base.FmuBase, "instantiate", "instantiate"),
                             (orchestrator.fmi.files, "extraction_folder", "extraction"),
                             (orchestrator.cosim.master, "initialise", "initialise"), (orchestrator.cosim.master, "run", "run"),
                             (plots, "run_plots", "plots"),
                             (orchestrator.outputs.results_writer.ResultsWriter, "finish", "results_tail")):
        wrap(owner, name, key)
    c0 = time.perf_counter()
    code = cli.main(["run", "--out", out_dir, "--fmu-dir", fmu_dir, *extra])
    command = time.perf_counter() - c0
    phases = {"interpreter": ENTRY - spawn, "imports": IMPORT, "freshness": spent["freshness"],
              "recording_setup": spent["recording_setup"], "open": spent["open"],
              "instantiate": spent["instantiate"], "extraction": spent["extraction"],
              "initialise": spent["initialise"] - spent["instantiate"],
              "loop": spent["run"] - spent["open"] - spent["initialise"] - spent["results_tail"],
              "results_tail": spent["results_tail"],
              "plots": spent["plots"],
              "other": command - spent["freshness"] - spent["recording_setup"] - spent["run"] - spent["plots"],
              "end": time.time() - spawn, "code": code}
    print("PHASES " + json.dumps(phases), flush=True)
    return code


if __name__ == "__main__":
    from orchestrator.common.process import leave

    leave(main(sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4:]), hard=True)   # as the command line leaves
