"""Run an SSP archive in fmpy (``fmpy.ssp.simulate_ssp``, unchanged) and print JSON.

Usage: python ssp_fmpy.py FILE.ssp [instance.variable ...]
Makes the one call that ``delta-cosim export-ssp`` documents (fmpy 0.3.32 reads neither the
DefaultExperiment nor the parameter bindings, so the times, the step and the parameter set
are passed) and prints, after ``RESULT ``, the series of each named connector: one row per
step, recorded after the step (fmpy labels it with the step's start time). Run in its own
process, so that fmpy's copies of the FMU libraries never meet libcosim's.
"""
import json
import sys
import xml.etree.ElementTree as ET
import zipfile

from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssv

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def main(archive, *names):
    with zipfile.ZipFile(archive) as z:
        de = ET.fromstring(z.read("SystemStructure.ssd")).find("ssd:DefaultExperiment", NS)
    start, stop = float(de.get("startTime", 0.0)), float(de.get("stopTime"))
    step = float(de.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize"))
    result = simulate_ssp(archive, start_time=start, stop_time=stop, step_size=step,
                          parameter_set=read_ssv(archive, resource="resources/parameters.ssv"))
    print("RESULT " + json.dumps({"steps": int(round((stop - start) / step)), "step_size": step,
                                  "names": list(names), "time": result["time"].tolist(),
                                  "series": [[float(row[n]) for n in names] for row in result]}), flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
