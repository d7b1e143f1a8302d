"""The Modelica Reference FMUs through ``delta-cosim run``, case by case against fmpy (issue 14).

Runs every model x interface case that fmpy's simulate_fmu runs (37: FMI 1.0, 2.0 and 3.0) as the conformance tests do
(tests/conformance/reference_cases.py holds the cases, the grids, fmpy's side and the comparison),
and prints one row per case: rows ours/fmpy's at the grid, the largest difference against fmpy
(normalised: |a - b| / max(1, |b|) in co-simulation, |a - b| / the signal's range in model
exchange), the signal and time where it is, and the verdict. Also checks that Clocks (Scheduled
Execution only) is refused with exit 2. With ``--write``, writes docs/conformance.md.
``--fmpy-only`` prints fmpy's side alone (grid, rows, event rows, columns, last time).

Run: REFERENCE_FMUS=DIR python benchmarks/conformance.py [--write] [--jobs N] [--fmpy-only]
Exit status: 0 when every case agrees (and Clocks is refused), 1 otherwise, 2 without the FMUs.
"""
import argparse
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "conformance"))

import reference_cases as rc  # noqa: E402

COMMAND = "REFERENCE_FMUS=../shared/reference-fmus python benchmarks/conformance.py --write"
DOC = ROOT / "docs" / "conformance.md"


def _clocks(root, work):
    """(exit status, stderr's first line) of ``delta-cosim run`` on each Scheduled-Execution-only FMU."""
    out = []
    for path in rc.refused(root):
        run = rc.run_cli(rc.run_command(path, work / f"refused-{path.stem}" / "out"),
                         work / f"refused-{path.stem}" / "out")
        lines = [line for line in run.stderr.splitlines() if line.strip()]
        out.append((f"{path.parent.name}/{path.stem}", run.returncode, lines))
    return out


def table(verdicts) -> list:
    """Markdown lines: one row per case."""
    lines = ["| case | rows (ours / fmpy) | largest difference | where | tolerance | verdict |",
             "| --- | ---: | ---: | --- | ---: | --- |"]
    for v in verdicts:
        where = f"{v.signal} at {v.at:g} s" if v.signal else ""
        verdict = "agrees" if v.ok else "DIFFERS: " + v.explain().split(": ", 1)[1].replace("|", "/")[:160]
        lines.append(f"| {v.case} | {v.rows} / {v.fmpy_rows} | {v.largest:.3g} | {where} | {v.tolerance:g} | {verdict} |")
    return lines


def fmpy_only(root, cases):
    with tempfile.TemporaryDirectory() as tmp:
        print(f"{'case':34s} {'grid (s)':22s} {'rows':>5s} {'at grid':>7s} {'events':>6s} {'cols':>4s} {'last t':>7s}")
        for case in cases:
            s = rc.fmpy_summary(case, root, Path(tmp))
            g = s["grid"]
            grid = f"{g.start:g}..{g.stop:g} by {g.step:g}"
            print(f"{case.id:34s} {grid:22s} {s['rows']:5d} {s['grid_rows']:7d} {s['events']:6d} "
                  f"{s['columns']:4d} {s['last_time']:7g}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {DOC.relative_to(ROOT)}")
    ap.add_argument("--jobs", type=int, default=2, help="command lines at once (default 2)")
    ap.add_argument("--fmpy-only", action="store_true", help="print fmpy's side of each case, run nothing of ours")
    args = ap.parse_args(argv)
    root = rc.reference_root()
    if root is None:
        print(rc.SKIP_REASON, file=sys.stderr)
        return 2
    cases = rc.cases(root)
    if args.fmpy_only:
        return fmpy_only(root, cases)
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(max_workers=args.jobs) as pool:
        work = Path(tmp)
        # only the command lines run on the pool: fmpy's simulate_fmu on two threads at once ends the
        # process (silently, exit 0) with these FMUs, so fmpy's side runs here, one case at a time
        futures = [pool.submit(rc.run_case, c, root, work) for c in cases]
        refused = pool.submit(_clocks, root, work)
        verdicts = [rc.check_case(c, root, f.result()) for c, f in zip(cases, futures)]
        refused = refused.result()
    lines = table(verdicts)
    agree = sum(v.ok for v in verdicts)
    refusals = []
    for name, code, err in refused:
        refusals.append(f"- {name}: exit {code} ({'as required' if code == 2 else 'expected 2'}): "
                        f"{err[0] if err else '(nothing on stderr)'}")
    summary = f"{agree} of {len(verdicts)} cases agree with fmpy {_fmpy_version()}."
    print("\n".join(lines + [""] + refusals + ["", summary]))
    if args.write:
        DOC.write_text(_document(lines, refusals, summary))
        print(f"written to {DOC.relative_to(ROOT)}")
    ok = agree == len(verdicts) == len(rc.EXPECTED_CASE_IDS) and all(code == 2 for _, code, _ in refused)
    return 0 if ok else 1


def _fmpy_version():
    import fmpy
    return fmpy.__version__


def _document(lines, refusals, summary) -> str:
    head = [
        "# Conformance: the Modelica Reference FMUs against fmpy",
        "",
        "Every model x interface case of the Modelica Reference FMUs (FMI 1.0, 2.0 and 3.0, linux64) that",
        f"fmpy {_fmpy_version()}'s `simulate_fmu` runs, through `delta-cosim run FILE.fmu --interface ...` on the",
        "DefaultExperiment grid (start = startTime else 0, stop = stopTime else start + 1 s, step = stepSize",
        "else (stop - start) / 500), compared with fmpy on the same grid. Feedthrough is fed",
        "expected/Feedthrough_in.csv with its integers clamped to +-2^53 (fmpy reads input files through",
        "float64). Roberts (a DAE) is out of scope; Clocks (Scheduled Execution only) must be refused.",
        "",
        "FMI 1.0 has one file per interface (fmi1/cs, fmi1/me; Resource has no model exchange build). Its",
        "Stair asks to end the run at 9 s in model exchange (fmiEventUpdate's terminateSimulation); a FMI 1.0",
        "slave has no way to ask (no fmiTerminated status), so the co-simulation Stair runs to 10 s in fmpy",
        "and here alike, its counter held at 10 (the FMU logs an error at the 10 s event and returns fmiOK).",
        "",
        f"- Co-simulation: |ours - fmpy| <= {rc.CS_TOL:g} * max(1, |fmpy|) for floats.",
        f"- Model exchange (CVode, relative tolerance {rc.ME_RELATIVE_TOLERANCE:g} on both sides): |ours - fmpy| <= "
        f"{rc.ME_TOL:g} * R, R the signal's range over fmpy's run (floored at {rc.ME_RANGE_FLOOR:g} * max(1, max |fmpy|)),",
        "  against fmpy's last row at each time (the row after any event there).",
        "- Integers, Enumerations and Booleans: equal. String and Binary (fmpy records neither) and UInt64's",
        "  maximum are checked by tests/conformance/test_reference_fmus.py against start values and inputs.",
        "- Largest difference: the normalised difference above (a case agrees when it is <= its tolerance).",
        "",
    ]
    tail = ["", *refusals, "", summary, "", "Made by:", "", "```", COMMAND, "```", ""]
    return "\n".join(head + lines + tail)


if __name__ == "__main__":
    sys.exit(main())
