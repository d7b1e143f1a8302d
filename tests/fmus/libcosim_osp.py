"""Run an OSP system structure in libcosim (``CosimExecution.from_osp_config_file``, unchanged) and print JSON.

Usage: python libcosim_osp.py PATH STEPS [instance.variable ...]
PATH is an OspSystemStructure.xml or the folder holding one. Steps STEPS times (at the file's base step, or
ecco's adaptive one) and prints, after ``RESULT ``, the series of each named Real variable (row k read after step
k + 1) and the time after each step (``times_ns``, libcosim's whole nanoseconds).
Run in its own process, so that libcosim's copies of the FMU libraries never meet fmpy's.
"""
import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy._internal import get_last_error_message


def main(path, steps, *names):
    try:
        ex = CosimExecution.from_osp_config_file(osp_path=path)
    except AssertionError:      # libcosimpy asserts on a NULL execution; the C library says why
        raise SystemExit(f"libcosim refused {path}: {get_last_error_message()}") from None
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {i: {v.name.decode(): v.reference for v in ex.slave_variables(n)} for i, n in index.items()}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    wanted = [n.split(".", 1) for n in names]
    series, times = [], []
    for _ in range(int(steps)):
        if not ex.step(1):
            raise SystemExit(f"libcosim step failed: {get_last_error_message()}")
        series.append([observer.last_real_values(index[i], [refs[i][v]])[0] for i, v in wanted])
        times.append(ex.status().current_time)
    print("RESULT " + json.dumps({"names": list(names), "series": series, "times_ns": times}), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
