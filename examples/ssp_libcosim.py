"""Run an SSP archive in libcosim (``CosimExecution.from_ssp_file``, unchanged) and print JSON.

Usage: python ssp_libcosim.py FILE.ssp [instance.variable ...]
Steps from the DefaultExperiment's start to its stop time at the OSP base step and prints, after
``RESULT ``: the series of each named variable (one row per base step, read after the
step: row k is at t0 + (k + 1) h) and, read back at the end, the value of every parameter the
archive's component .ssv files set; ``failed`` says at which step libcosim stopped, if it did
(the series then ends there). Run in its own process, so that libcosim's copies of the
FMU libraries never meet fmpy's.
"""
import json
import sys
import xml.etree.ElementTree as ET
import zipfile

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy._internal import get_last_error_message

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def experiment(archive):
    """(start, stop, base step) in s, and {instance: {variable: SSV type}} of the bound .ssv files."""
    with zipfile.ZipFile(archive) as z:
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        de = ssd.find("ssd:DefaultExperiment", NS)
        step = float(de.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize"))
        bound = {}
        for comp in ssd.iterfind(".//ssd:Component", NS):
            for binding in comp.iterfind(".//ssd:ParameterBinding", NS):
                ssv = ET.fromstring(z.read(binding.get("source")))
                bound[comp.get("name")] = {p.get("name"): p[0].tag.split("}")[1]
                                           for p in ssv.iterfind(".//ssv:Parameter", NS)}
    return float(de.get("startTime", 0.0)), float(de.get("stopTime")), step, bound


def main(archive, *names):
    start, stop, step, bound = experiment(archive)
    steps = int(round((stop - start) / step))
    log_output_level(CosimLogLevel.WARNING)     # e.g. a parameter it could not apply
    try:
        ex = CosimExecution.from_ssp_file(archive)
    except AssertionError:      # libcosimpy asserts on a NULL execution; the C library says why
        raise SystemExit(f"libcosim refused {archive}: {get_last_error_message()}") from None
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {i: {v.name.decode(): v.reference for v in ex.slave_variables(n)} for i, n in index.items()}
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    wanted = [(n.split(".", 1)[0], n.split(".", 1)[1]) for n in names]

    def sample():
        return [observer.last_real_values(index[i], [refs[i][v]])[0] for i, v in wanted]
    series, failed = [], None
    for k in range(steps):
        if not ex.step(1):
            failed = {"step": k, "message": get_last_error_message()}
            break
        series.append(sample())
    readers = {"Real": observer.last_real_values, "Integer": observer.last_integer_values,
               "Boolean": observer.last_boolean_values, "String": observer.last_string_values}
    values = {}
    for instance, params in bound.items():
        for name, kind in params.items():
            value = readers[kind](index[instance], [refs[instance][name]])[0]
            values[f"{instance}.{name}"] = value.decode() if isinstance(value, bytes) else value
    print("RESULT " + json.dumps({"steps": steps, "step_size": step, "names": list(names), "series": series,
                                  "values": values, "failed": failed}), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
