"""Step one FMU alone in libcosim (a second, independent FMI master) and print its outputs as JSON.

Usage: python libcosim_run.py FMU STEP_S STEPS 'name=value;...'
Run in its own process so that libcosim's copy of the FMU library never meets fmpy's.
"""
import json
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave


def main(fmu, step, steps, assignments):
    step_ns = int(round(float(step) * 1e9))
    execution = CosimExecution.from_step_size(step_ns)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="alone"))
    variables = {v.name.decode(): v for v in execution.slave_variables(index)}
    for item in filter(None, assignments.split(";")):
        name, value = item.split("=")
        execution.real_initial_value(index, variables[name].reference, float(value))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    outputs = sorted(n for n, v in variables.items() if int(v.causality) == 2)  # 2: output
    execution.step(int(steps))
    values = observer.last_real_values(index, [variables[n].reference for n in outputs])
    print("RESULT " + json.dumps(dict(zip(outputs, values))), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
