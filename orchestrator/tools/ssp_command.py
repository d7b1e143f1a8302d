"""``delta-cosim export-ssp``: the scenario as an SSP 1.0 archive (:func:`orchestrator.tools.ssp_export.export_ssp`),
and what to call to run it elsewhere (libcosim, fmpy).

Light at import, as the command line needs: the exporter is imported when the command runs.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .arguments import add_fmu_dir, add_scenario, add_stop_time, scenario_from_args
from .prepare import built_fmus

SSP_HELP = """\
The archive holds SystemStructure.ssd (components, connectors with units, connections with a
LinearTransformation where port maps or units differ, the master step as an OSP FixedStepAlgorithm
and each component's own step as an OSP StepSizeHint), the FMUs under resources/, and the values
our master sets (parameters, step_size_parameter, [[initial]] links) as resources/<instance>.ssv,
bound to each component. libcosim runs it as it is: CosimExecution.from_ssp_file("FILE.ssp").

fmpy 0.3.32 ignores the bindings and the DefaultExperiment; pass the times, the step and the
system's parameter set (printed with the actual values):
  from fmpy.ssp.simulation import simulate_ssp; from fmpy.ssp.ssd import read_ssv
  simulate_ssp("FILE.ssp", stop_time=10.0, step_size=0.0005,
               parameter_set=read_ssv("FILE.ssp", resource="resources/parameters.ssv"))
It applies no transformation and runs every FMU at one step: the command says when the archive
needs either. Model Exchange and FMI 3.0 FMUs are refused (libcosim runs FMI 2.0 co-simulation).

What SSP cannot say ([metrics], [[initial]], the scheme, each component's contract, port map,
step_size_parameter and which of our FMUs it is) goes into an annotation of type org.delta-cosim,
which other tools ignore: "delta-cosim run FILE.ssp" runs the archive as the scenario it came from."""
"""The command's description, shown by its help."""


def add_parser(subparsers) -> None:
    """The ``export-ssp`` command and its arguments, in ``subparsers`` (of :func:`orchestrator.cli.build_parser`)."""
    x = subparsers.add_parser("export-ssp", help="write the scenario as an SSP 1.0 archive for libcosim and fmpy",
                              description=SSP_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scenario(x, "scenario TOML file (default: the paper's star), SSP archive or OSP system structure")
    x.add_argument("--out", metavar="FILE.ssp", help="the archive to write (default out/<scenario>.ssp)")
    add_stop_time(x)
    add_fmu_dir(x)
    x.set_defaults(func=cmd_export_ssp)


def cmd_export_ssp(args) -> None:
    """The archive (default out/<scenario>.ssp), then what it holds and how libcosim and fmpy run it; a note
    for each thing fmpy cannot run as exported."""
    from .ssp_export import export_ssp, fmpy_call

    scenario = scenario_from_args(args)
    out = Path(args.out) if args.out else Path("out") / f"{Path(scenario.source).stem}.ssp"
    export = export_ssp(scenario, built_fmus(args.fmu_dir, scenario), out)
    names = ", ".join(f"{c.name} ({c.step * 1e3:g} ms)" for c in export.components)
    print(f"wrote {out}: {names}; {export.connections} connections ({export.transformations} with a linear "
          f"transformation); {export.start_time:g} to {export.stop_time:g} s at a base step of "
          f"{export.step_size * 1e3:g} ms")
    print(f"libcosim: CosimExecution.from_ssp_file({str(out)!r}), then step it "
          f"{round((export.stop_time - export.start_time) / export.step_size)} times")
    print(f"fmpy:     {fmpy_call(export)}")
    for limit in export.fmpy_limits:
        print(f"note: fmpy.ssp cannot run this archive as exported: {limit}")
