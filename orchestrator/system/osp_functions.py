"""The functions of OSP system structures and the signal connections that wire them, read as libcosim's
``osp_config_parser`` reads them (libcosim 0.11), and turned into what the master runs.

* ``<LinearTransformation name factor offset>``: signals ``in`` and ``out``; out = factor * in + offset.
* ``<Sum name inputCount>``: signals ``in[0]`` .. ``in[n-1]`` and ``out``; out = the sum of the inputs (Reals).
* ``<VectorSum name inputCount dimension>``: signal groups ``in[0]`` .. ``in[n-1]`` (signals ``in[i][j]``) and
  ``out`` (signals ``out[j]``), j = 0 .. dimension - 1; out[j] = the sum over i of in[i][j].
* ``<SignalConnection>``: one ``<Variable simulator name>`` and one ``<Signal function name>``, an output to an
  ``in`` signal, an ``out`` signal to an input. ``<SignalGroupConnection>``: one ``<VariableGroup simulator
  name>`` and one ``<SignalGroup function name>``: the group's variables (a top-level group of the simulator's
  OspModelDescription.xml; its first ``dimension``) to the signal group's signals, in order.

Every signal of a function must be connected, once. libcosim evaluates its functions after the simulators' outputs
are transferred, once per step, and their outputs reach the inputs at the same communication point: a function is
then a connection that transforms or sums what it carries (``Scenario.transforms``, ``Scenario.sums``), which is
what this module makes of it. libcosim has no ``VectorLinearTransformation``: it is refused, saying so.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..common.errors import ScenarioError
from .osp_xml import number, tag


@dataclass(frozen=True)
class Function:
    """One function of ``<Functions>``."""

    name: str
    kind: str                    #: LinearTransformation, Sum or VectorSum
    factor: float = 1.0          #: LinearTransformation
    offset: float = 0.0          #: LinearTransformation
    inputs: int = 1              #: Sum, VectorSum: inputCount
    dimension: int = 1           #: VectorSum

    def signals(self) -> list:
        """[(signal name, "in" or "out", input index, element index)] of every signal of the function."""
        if self.kind == "LinearTransformation":
            return [("in", "in", 0, 0), ("out", "out", 0, 0)]
        if self.kind == "Sum":
            return [(f"in[{i}]", "in", i, 0) for i in range(self.inputs)] + [("out", "out", 0, 0)]
        return ([(f"in[{i}][{j}]", "in", i, j) for i in range(self.inputs) for j in range(self.dimension)]
                + [(f"out[{j}]", "out", 0, j) for j in range(self.dimension)])

    def group(self, name: str):
        """The signals of the signal group ``name`` (a VectorSum's ``in[i]`` or ``out``), or None."""
        if self.kind != "VectorSum":
            return None
        if name == "out":
            return [f"out[{j}]" for j in range(self.dimension)]
        if name in {f"in[{i}]" for i in range(self.inputs)}:
            return [f"{name}[{j}]" for j in range(self.dimension)]
        return None


def _count(el, key: str, where: str) -> int:
    text = el.get(key)
    try:
        value = int(text)
    except (TypeError, ValueError):
        value = 0
    if value < 1:
        raise ScenarioError(f"{where} {key} = {text!r} must be a whole number >= 1")
    return value


def read_functions(functions, where) -> dict:
    """{name: Function} of ``<Functions>`` (None: none). ``where(el)`` places an element."""
    out = {}
    if functions is None:
        return out
    for el in functions:
        if not isinstance(el.tag, str):
            continue
        kind, name = tag(el), el.get("name")
        if kind == "VectorLinearTransformation":
            raise ScenarioError(f"{where(el)} name = {name!r}: libcosim has no VectorLinearTransformation (its "
                                f"schema and parser know LinearTransformation, Sum and VectorSum), and neither does "
                                f"delta-cosim")
        if kind not in ("LinearTransformation", "Sum", "VectorSum"):
            raise ScenarioError(f"{where(el)} in <Functions>: a function delta-cosim does not know (libcosim's are "
                                f"LinearTransformation, Sum and VectorSum)")
        if not name or name in out:
            raise ScenarioError(f"{where(el)} name = {name!r} must be given, once per function")
        if kind == "LinearTransformation":
            out[name] = Function(name, kind, number(el.get("factor", "1.0"), f"{where(el)} factor"),
                                 number(el.get("offset", "0.0"), f"{where(el)} offset"))
        else:
            out[name] = Function(name, kind, inputs=_count(el, "inputCount", where(el)),
                                 dimension=_count(el, "dimension", where(el)) if kind == "VectorSum" else 1)
    return out


class Signals:
    """The signal connections of one structure: each function signal's variable ("simulator.variable")."""

    def __init__(self, functions: dict):
        self.functions, self.ends, self.targets = functions, {}, {}

    def connect(self, function: str, signal: str, variable: str, causality: str, where: str) -> None:
        """``function``'s ``signal`` to ``variable`` (its FMU causality ``causality``): an output to an ``in``
        signal, an ``out`` signal to an input; each signal once."""
        f = self.functions.get(function)
        known = {s[0]: s[1] for s in f.signals()} if f is not None else {}
        if signal not in known:
            raise ScenarioError(f"{where}: {function}:{signal} is no signal of a function in <Functions>"
                                + (f" ({f.kind} {function!r} has {', '.join(known)})" if f is not None else ""))
        if (function, signal) in self.ends:
            raise ScenarioError(f"{where}: a second connection to {function}:{signal} (libcosim connects one "
                                f"variable to each signal)")
        want = "output" if known[signal] == "in" else "input"
        if causality != want:
            raise ScenarioError(f"{where}: {function}:{signal} needs an {want}, but {variable} is an {causality}")
        if want == "input" and variable in self.targets:
            raise ScenarioError(f"{where}: {variable} is fed twice (by {function}:{signal} and by "
                                f"{':'.join(self.targets[variable])})")
        if want == "input":
            self.targets[variable] = (function, signal)
        self.ends[function, signal] = variable

    def group(self, function: str, name: str, where: str) -> list:
        """The signals of ``function``'s signal group ``name``; ScenarioError for one it does not have."""
        f = self.functions.get(function)
        signals = f.group(name) if f is not None else None
        if signals is None:
            raise ScenarioError(f"{where}: {function}:{name} is no signal group of a VectorSum in <Functions> (a "
                                f"VectorSum's groups are in[0] .. in[n-1] and out)")
        return signals

    def wiring(self, file) -> tuple:
        """([(from, to)], {(from, to): (factor, offset)}, {to: (from, ...)}): every function as the connections
        it makes; a signal left unconnected is refused, naming it."""
        pairs, transforms, sums = [], {}, {}
        for f in self.functions.values():
            for signal, _, _, _ in f.signals():
                if (f.name, signal) not in self.ends:
                    raise ScenarioError(f"{file}: the {f.kind} {f.name!r} has no connection to its signal "
                                        f"{signal!r}: every signal of a function must be connected")
            for j in range(f.dimension):
                out = self.ends[f.name, "out" if f.kind != "VectorSum" else f"out[{j}]"]
                if f.kind == "LinearTransformation":
                    source = self.ends[f.name, "in"]
                    pairs.append((source, out))
                    if (f.factor, f.offset) != (1.0, 0.0):
                        transforms[source, out] = (f.factor, f.offset)
                    continue
                terms = tuple(self.ends[f.name, f"in[{i}]" if f.kind == "Sum" else f"in[{i}][{j}]"]
                              for i in range(f.inputs))
                pairs.extend((a, out) for a in terms)
                if len(terms) > 1:
                    sums[out] = terms
        return pairs, transforms, sums
