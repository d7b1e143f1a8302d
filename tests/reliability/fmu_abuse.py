"""Abuse one FMU through fmpy's raw FMI 2.0 calls; print one JSON line per case, then DONE.

Usage: python fmu_abuse.py FMU
Each case uses a fresh instance: bad parameter values (NaN, inf, huge), bad input values,
values of the wrong type, unknown value references, and calls out of order. Every call must
return an FMI status; a status other than OK must come with a new log line. After fmi2Fatal
nothing more is called on that instance (FMI 2.0), which is then left allocated.
"""
import json
import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from orchestrator.common.process import leave

H = 5e-4
BAD = (math.nan, math.inf, -math.inf, 1e300, -1e300)


class Case:
    def __init__(self, md, folder, log):
        self.md, self.log, self.calls = md, log, []
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="abuse")
        self.fatal = False

    def call(self, name, fn, *args):
        if self.fatal:
            return None
        before = len(self.log)
        try:
            fn(*args)
            status = 0
        except FMICallException as exc:
            status = exc.status
        except Exception as exc:      # fmpy refused before calling the FMU (e.g. a type it cannot convert)
            self.calls.append({"call": name, "status": "refused by fmpy", "why": repr(exc)})
            return None
        said = self.log[before:]
        self.calls.append({"call": name, "status": status, "log": said[-1] if said else ""})
        if status != 0 and not said:
            raise AssertionError(f"{name} returned status {status} without a log message")
        self.fatal = status == 4
        return status

    def start(self, start=0.0):
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: self.log.append(
            msg.decode("utf-8", "replace")))
        from fmpy.fmi2 import defaultCallbacks
        callbacks.allocateMemory, callbacks.freeMemory = defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
        self._callbacks = callbacks
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self.call("fmi2SetupExperiment", self.fmu.setupExperiment, None, start, None)
        self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def init(self):
        return self.call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def steps(self, count=3):
        for k in range(count):
            if self.call(f"fmi2DoStep({k * H:g})", self.fmu.doStep, k * H, H) not in (0, 1):
                return

    def end(self):
        if not self.fatal:
            self.call("fmi2Terminate", self.fmu.terminate)
        if not self.fatal:
            self.fmu.fmi2FreeInstance(self.fmu.component)


def cases(md):
    """(label, function(case)) for every abuse of this FMU."""
    var = {v.name: v for v in md.modelVariables}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    params = [v for v in reals if v.causality == "parameter"]
    inputs = [v for v in reals if v.causality == "input"]
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    others = [v for v in md.modelVariables if v.type in ("Integer", "String") and v.causality == "parameter"]
    plant_pose = [var[f"theta0[{i}]"] for i in (1, 2, 3)] if "theta0[1]" in var else []

    def prepare(c):
        for v in plant_pose:        # a pose that can be assembled, where the plant needs one
            c.call(f"fmi2SetReal({v.name})", c.fmu.setReal, [v.valueReference], [0.17135])

    def read_outputs(c):
        c.call("fmi2GetReal(outputs)", c.fmu.getReal, [v.valueReference for v in outputs if v.type == "Real"])

    out = []
    for v in params:
        for bad in BAD:
            def f(c, v=v, bad=bad):
                c.start(); prepare(c)
                c.call(f"fmi2SetReal({v.name}={bad!r})", c.fmu.setReal, [v.valueReference], [bad])
                if c.init() in (0, 1):
                    c.steps(); read_outputs(c)
            out.append((f"parameter {v.name} = {bad!r}", f))
    for v in inputs:
        for bad in BAD:
            def f(c, v=v, bad=bad):
                c.start(); prepare(c)
                if c.init() in (0, 1):
                    c.call(f"fmi2SetReal({v.name}={bad!r})", c.fmu.setReal, [v.valueReference], [bad])
                    c.steps(); read_outputs(c)
            out.append((f"input {v.name} = {bad!r}", f))
    real = (params or inputs or reals)[0]
    for v in others:
        def f(c, v=v):
            c.start(); prepare(c)
            c.call(f"fmi2SetReal on {v.type} {v.name}", c.fmu.setReal, [v.valueReference], [3.7])
            c.init(); c.steps()
        out.append((f"setReal on {v.type} {v.name}", f))
    wrong = [
        ("setInteger on a Real", lambda c: c.call("fmi2SetInteger", c.fmu.setInteger, [real.valueReference], [7])),
        ("setString on a Real", lambda c: c.call("fmi2SetString", c.fmu.setString, [real.valueReference], ["x"])),
        ("setBoolean on a Real", lambda c: c.call("fmi2SetBoolean", c.fmu.setBoolean, [real.valueReference], [True])),
        ("getString of a Real", lambda c: c.call("fmi2GetString", c.fmu.getString, [real.valueReference])),
        ("setReal of an unknown reference", lambda c: c.call("fmi2SetReal(9999)", c.fmu.setReal, [9999], [1.0])),
        ("getReal of an unknown reference", lambda c: c.call("fmi2GetReal(9999)", c.fmu.getReal, [9999])),
    ]
    for label, g in wrong:
        def f(c, g=g):
            c.start(); prepare(c); g(c)
            if c.init() in (0, 1):
                c.steps()
        out.append((label, f))

    def before_init(c):
        c.start(); prepare(c); c.steps(1)

    def twice(c):
        c.start(); prepare(c); c.init(); c.init(); c.steps(1)

    def fixed_after_init(c):
        c.start(); prepare(c); c.init()
        c.call(f"fmi2SetReal({real.name}) after init", c.fmu.setReal, [real.valueReference], [1.0]); c.steps(1)

    def after_terminate(c):
        c.start(); prepare(c); c.init(); c.steps(1)
        c.call("fmi2Terminate", c.fmu.terminate); c.steps(1); read_outputs(c)

    def enter_again(c):
        c.start(); prepare(c); c.init()
        c.call("fmi2EnterInitializationMode again", c.fmu.enterInitializationMode); c.steps(1)

    def odd_steps(c):
        c.start(); prepare(c); c.init()
        for h in (-H, 0.0, math.nan, math.inf, 1e300):
            c.call(f"fmi2DoStep(h={h!r})", c.fmu.doStep, 0.0, h)

    def state_before_init(c):
        c.start(); prepare(c)
        c.call("fmi2GetFMUstate before init", c.fmu.getFMUstate); c.init(); c.steps(1)

    out += [("doStep before exitInitializationMode", before_init), ("exitInitializationMode twice", twice),
            ("set a fixed parameter after initialisation", fixed_after_init),
            ("doStep and getReal after terminate", after_terminate),
            ("enterInitializationMode after initialisation", enter_again),
            ("doStep with negative, zero, NaN, inf and huge steps", odd_steps),
            ("getFMUstate in initialisation mode", state_before_init)]
    return out


def main(path):
    md = read_model_description(path, validate=False)
    folder = extract(path)
    for label, f in cases(md):
        print("CASE " + json.dumps(label), flush=True)
        case = Case(md, folder, [])
        try:
            f(case)
            case.end()
            verdict = "answered"
        except AssertionError as exc:
            verdict = f"unanswered: {exc}"
        print("RESULT " + json.dumps({"case": label, "verdict": verdict, "fatal": case.fatal,
                                      "calls": case.calls}), flush=True)
    print("DONE", flush=True)


if __name__ == "__main__":
    main(sys.argv[1])
    leave(0)
