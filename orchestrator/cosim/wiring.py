"""The wiring of a scenario's FMUs, checked before any FMU is instantiated (no FMI calls here but look-ups).

What it holds: the scalar links of the connections (a vector variable expands to its elements),
each instance's communication step (a whole multiple r_i of the master step h), the values set
in each instance (its parameters and ``step_size_parameter``), the order in which the FMUs leave
initialisation (each source of an ``[[initial]]`` link before its receiver), the connections that
carry a linear transformation (input = factor * source + offset), and the row: every output of
every FMU, FMU by FMU in the scenario's order, with where each fed input comes from
(:class:`WiredFmu`). Used by the master (:mod:`orchestrator.cosim.master`) and the SSP export
(:mod:`orchestrator.tools.ssp_export`). Raises :class:`~orchestrator.common.errors.ScenarioError`
naming what is wrong.
"""
from __future__ import annotations

from dataclasses import dataclass

from components.stepping import same_step, whole_steps

from ..fmi.values import is_float, kind_family
from ..system.inputs import read_input_file
from ..system.scenario import Scenario, ScenarioError


def expand(fmu, name: str) -> list:
    """The scalar variables of ``name`` in ``fmu`` (a vector's elements, or the name itself)."""
    try:
        return fmu.elements(name)
    except KeyError:
        raise ScenarioError(f"FMU '{fmu.name}' ({fmu.path.name}) has no variable '{name}'") from None


def scalar_links(fmus: dict, pairs) -> list:
    """[(ia, x, ib, y)]: the scalar links of ``pairs`` ("instance.variable" source, target), element by element."""
    out = []
    for a, b in pairs:
        (ia, va), (ib, vb) = a.split(".", 1), b.split(".", 1)
        ea, eb = expand(fmus[ia], va), expand(fmus[ib], vb)
        if len(ea) != len(eb):
            raise ScenarioError(f"cannot connect {a} ({len(ea)} values) to {b} ({len(eb)} values)")
        out.extend((ia, x, ib, y) for x, y in zip(ea, eb))
    return out


def fmu_steps(scenario: Scenario, fmus: dict) -> dict:
    """Each instance's communication step (s), checked: a whole multiple of the master step that divides the
    run, and a fixed-step FMU's own step. Refuses a second instance of a once-per-process FMU."""
    h, span, steps, seen = scenario.step_size, scenario.stop_time - scenario.start_time, {}, {}
    for spec in scenario.fmus:
        fmu = fmus[spec.name]
        fixed = fmu.fixed_step()
        step = spec.step(h, fixed)
        where = f"FMU '{spec.name}' ({fmu.path.name})"
        if fixed is not None and not same_step(fixed, step):
            raise ScenarioError(f"{where} cannot handle a variable communication step and declares stepSize = "
                                f"{fixed} s, but [fmus.{spec.name}].step_size is {step!r} s")
        if not whole_steps(step, h):
            raise ScenarioError(f"{where}: its step {step!r} s is not a whole multiple of the master step "
                                f"[master].step_size = {h!r} s")
        if scenario.ecco is None and whole_steps(span, step) is None:     # ecco's steps vary
            raise ScenarioError(f"{where}: the run of {span!r} s (stop_time - start_time) is not a whole number of "
                                f"its steps of {step!r} s")
        steps[spec.name] = h if whole_steps(step, h) == 1 else step
        if fmu.capability("canBeInstantiatedOnlyOncePerProcess"):
            key = fmu.md.guid
            if key in seen:
                raise ScenarioError(f"FMU '{spec.name}' and '{seen[key]}' are the same FMU ({fmu.path.name}), "
                                    f"which can be instantiated only once per process")
            seen[key] = spec.name
    return steps


@dataclass(frozen=True)
class Transformed:
    """A fed input's source that goes through a linear transformation: factor * row[position] + offset."""

    position: int
    factor: float
    offset: float


@dataclass(frozen=True)
class Summed:
    """A fed input's source that is the sum of several outputs (OSP's Sum and VectorSum functions):
    sum of row[p] over ``positions``, in order."""

    positions: tuple


@dataclass
class WiredFmu:
    """One FMU in the loop: its outputs' place in the row and where its fed inputs come from."""

    fmu: object                  #: the loaded FMU (through its port maps)
    output_names: list           #: all its outputs, recorded
    offset: int                  #: position of its first output in the row
    step: float                  #: its communication step, s
    ratio: int                   #: its step in master steps
    sources: dict                #: fed input -> row position of its source, a Transformed or Summed one, or
                                 #: (table, column) of an input file
    read_all: object = None      #: set once instantiated: (t s) -> every output, each Real checked finite
    non_finite: str = "stop"     #: a NaN or infinite output: "stop" the run (FmuError) or "record" it, noted once
    noted_non_finite: bool = False   #: whether a recorded NaN or infinite output was noted

    @property
    def end(self) -> int:
        return self.offset + len(self.output_names)


def instance_parameters(spec, step: float) -> dict:
    """{variable: value} the master sets in the instance ``spec``: its parameters, and its communication step
    ``step`` (s) under its ``step_size_parameter``, if it names one."""
    params = dict(spec.parameters)
    if spec.step_size_parameter:
        params[spec.step_size_parameter] = step
    return params


def wire(scenario: Scenario, fmus: dict, steps: dict):
    """Check names, causalities and types and lay out the row; returns (members, initial links, names)."""
    order = [s.name for s in scenario.fmus]
    for spec in scenario.fmus:
        fmu = fmus[spec.name]
        for key in instance_parameters(spec, steps[spec.name]):
            try:
                fmu.element(key)
            except KeyError:
                raise ScenarioError(f"[fmus.{spec.name}.parameters].{key}: FMU '{spec.name}' "
                                    f"({fmu.path.name}) has no variable '{key}'") from None
    links, initial = scalar_links(fmus, scenario.connections), scalar_links(fmus, scenario.initial)
    outputs = {i: f.output_names() for i, f in fmus.items()}
    for ia, x, ib, y in links + initial:
        if x not in outputs[ia]:
            raise ScenarioError(f"'{ia}.{x}' is not an output of FMU '{ia}'")
        a, b = fmus[ia].kind(x), fmus[ib].kind(y)
        if kind_family(a) != kind_family(b):
            raise ScenarioError(f"cannot connect {ia}.{x} (a {a}) to {ib}.{y} (a {b}): connections join like types")
    fed_once(scenario, fmus)
    initial_order(order, initial)
    offsets, pos = {}, 0
    for i in order:
        offsets[i], pos = pos, pos + len(outputs[i])
    fed = {i: {y: offsets[ia] + outputs[ia].index(x) for ia, x, ib, y in links if ib == i} for i in order}
    for (ia, x, ib, y), (factor, offset) in transformed_links(scenario, fmus).items():
        fed[ib][y] = Transformed(fed[ib][y], factor, offset)
    for ib, y, terms in summed_links(scenario, fmus):
        fed[ib][y] = Summed(tuple(offsets[ia] + outputs[ia].index(x) for ia, x in terms))
    for spec in scenario.inputs:
        fmu = fmus[spec.fmu]
        table = read_input_file(spec.file, fmu, f"{scenario.source}: [[inputs]] {spec.file}")
        for column, name in enumerate(table.names):
            if name in fed[spec.fmu]:
                source = next(f"{ia}.{x}" for ia, x, ib, y in links if ib == spec.fmu and y == name)
                raise ScenarioError(f"{scenario.source}: [[inputs]] {spec.file}: column {name!r} feeds "
                                    f"{spec.fmu}.{name}, which the connection from {source} already feeds")
            fed[spec.fmu][name] = (table, column)
    members = [WiredFmu(fmus[i], outputs[i], offsets[i], steps[i], whole_steps(steps[i], scenario.step_size),
                        fed[i], non_finite=scenario.non_finite) for i in order]
    return members, initial, [f"{i}.{v}" for i in order for v in outputs[i]]


def fed_once(scenario: Scenario, fmus: dict) -> None:
    """Refuses an input element that two connections feed (``u`` and ``u[1]`` alike), naming both sources; a
    sum's terms are one source."""
    plain = scalar_links(fmus, [(a, b) for a, b in scenario.connections if b not in scenario.sums])
    summed = [("+".join(f"{ia}.{x}" for ia, x in terms), ib, y) for ib, y, terms in summed_links(scenario, fmus)]
    seen = {}
    for source, ib, y in [(f"{ia}.{x}", ib, y) for ia, x, ib, y in plain] + summed:
        if (ib, y) in seen:
            raise ScenarioError(f"{ib}.{y} is fed twice, by {seen[ib, y]} and by {source}: an input has one "
                                "source (a sum of outputs is written as one connection with several sources)")
        seen[ib, y] = source


def transformed_links(scenario: Scenario, fmus: dict) -> dict:
    """{(ia, x, ib, y): (factor, offset)}: the scalar links of the connections that carry a transformation,
    which joins floating-point variables only."""
    out = {}
    for (a, b), transform in scenario.transforms.items():
        for ia, x, ib, y in scalar_links(fmus, [(a, b)]):
            kinds = fmus[ia].kind(x), fmus[ib].kind(y)
            if not all(is_float(k) for k in kinds):
                raise ScenarioError(f"{scenario.source}: the connection {a} -> {b} has a linear transformation "
                                    f"(factor {transform[0]!r}, offset {transform[1]!r}), but {ia}.{x} -> {ib}.{y} "
                                    f"joins a {kinds[0]} to a {kinds[1]}: only Reals are transformed")
            out[ia, x, ib, y] = transform
    return out


def summed_links(scenario: Scenario, fmus: dict) -> list:
    """[(ib, y, [(ia, x), ...])]: each scalar input fed by a sum (``scenario.sums``), with its terms, which are
    Reals; a vector input is summed element by element."""
    out = []
    for to, terms in scenario.sums.items():
        links = scalar_links(fmus, [(a, to) for a in terms])
        for ia, x, ib, y in links:
            kinds = fmus[ia].kind(x), fmus[ib].kind(y)
            if not all(is_float(k) for k in kinds):
                raise ScenarioError(f"{scenario.source}: {to} is fed by a sum of {', '.join(terms)}, but {ia}.{x} -> "
                                    f"{ib}.{y} joins a {kinds[0]} to a {kinds[1]}: only Reals are summed")
        by_target = {}
        for ia, x, ib, y in links:
            by_target.setdefault((ib, y), []).append((ia, x))
        out.extend((ib, y, terms_of) for (ib, y), terms_of in by_target.items())
    return out


def initial_order(order: list, initial: list) -> list:
    """The order in which the FMUs leave initialisation: each source of an [[initial]] link before its
    receiver, the listing order breaking ties; a cycle of initial links is refused, naming it."""
    before = {i: {ia for ia, x, ib, y in initial if ib == i and ia != i} for i in order}
    for ia, x, ib, y in initial:
        if ia == ib:
            raise ScenarioError(f"initial connection {ia}.{x} -> {ib}.{y}: an FMU cannot initialise itself")
    done = []
    while len(done) < len(order):
        ready = [i for i in order if i not in done and before[i] <= set(done)]
        if not ready:
            left = [i for i in order if i not in done]
            raise ScenarioError(f"the [[initial]] links between {', '.join(left)} form a cycle: no FMU can leave "
                                f"initialisation first")
        done.append(ready[0])
    return done
