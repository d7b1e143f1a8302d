"""Moving typed values in and out of an FMU: one reader and one writer for FMI 1.0, 2.0 and 3.0 alike.

* :func:`real_reader` / :func:`real_writer`: the master's hot path, scalar Reals (Float64) through
  the raw ctypes call bound once to its arrays (the version supplies the call and its arguments:
  FMI 1.0's ``fmiGetReal(c, vr, n, value)``, FMI 2.0's ``fmi2GetReal(c, vr, n, value)``, FMI 3.0's
  ``fmi3GetFloat64(c, vr, n, value, n)``).
* :class:`TypedPlan`, :func:`typed_reader` / :func:`typed_writer`: any mix of types and arrays,
  one FMI call per type (the version supplies the per-type get and set).
* :func:`normalised`: values from fmpy as the master keeps them (:mod:`orchestrator.fmi.values`).
"""
from __future__ import annotations

from functools import partial


def size(shape: tuple) -> int:
    """The number of values in an array of dimensions ``shape`` (1 for a scalar, shape ())."""
    n = 1
    for d in shape:
        n *= d
    return n


def flatten(value):
    """The scalars of a nested list or tuple, row-major."""
    for v in value:
        if isinstance(v, (list, tuple)):
            yield from flatten(v)
        else:
            yield v


def normalised(kind: str, values) -> list:
    """Values from fmpy as the master keeps them: Booleans 0/1, Strings as text (FMI 2.0 gives bytes)."""
    if kind == "Boolean":
        return [int(bool(v)) for v in values]
    if kind == "String":
        return [v.decode("utf-8", "replace") if isinstance(v, bytes) else ("" if v is None else v) for v in values]
    if kind in ("Real", "Float64", "Float32"):
        return [float(v) for v in values]
    return list(values)


def real_reader(call: str, fn, args: tuple, buf, check):
    """A function returning the Reals in ``buf`` as a list after the raw ctypes ``fn(*args)`` filled it:
    the arrays are built once, where fmpy's getReal builds them and wraps the call in Python on every
    call, and the master reads every FMU every step (20,000 steps a run). A status worse than a warning
    goes to ``check(call, status)``."""
    bound = partial(fn, *args)

    def read():
        status = bound()
        if status > 1:
            check(call, status)
        return buf[:]
    return read


def real_writer(call: str, fn, args: tuple, buf, check):
    """A function setting the Reals from a sequence: into ``buf``, then the raw ctypes ``fn(*args)``."""
    bound = partial(fn, *args)

    def write(values):
        buf[:] = values
        status = bound()
        if status > 1:
            check(call, status)
    return write


class TypedPlan:
    """How to move the values of ``names`` in one FMI call per type: for each type the value references
    of the variables involved (each once, whole arrays) and their value count, and where each name's
    value sits in its type's values."""

    def __init__(self, fmu, names):
        self.groups, self.picks, self._starts = {}, [], {}
        for name in names:
            var, flat = fmu.element(name)
            kind = "Enumeration" if var.type == "Enumeration" else var.type
            refs, count = self.groups.setdefault(kind, ([], 0))
            starts = self._starts.setdefault(kind, {})
            if var.valueReference not in starts:
                starts[var.valueReference] = count
                refs.append(var.valueReference)
                self.groups[kind] = (refs, count + size(fmu.shape(var)))
            self.picks.append((kind, starts[var.valueReference] + (flat or 0)))

    def whole_values(self, kind: str, values, current) -> list:
        """The whole values of ``kind``'s variables with ``values`` (one per name) put in place; ``current()``
        reads them first when the names do not cover every element."""
        refs, count = self.groups[kind]
        mine = [(pos, v) for (k, pos), v in zip(self.picks, values) if k == kind]
        whole = [None] * count
        for pos, v in mine:
            if isinstance(v, list):            # a whole array given as one value
                whole[pos:pos + len(v)] = v
            else:
                whole[pos] = v
        if any(v is None for v in whole):
            now = current()
            whole = [n if w is None else w for w, n in zip(whole, now)]
        return whole


def typed_reader(plan: TypedPlan, get):
    """A function returning the values of the plan's names, one ``get(kind, refs, count)`` per type."""
    def read():
        got = {kind: get(kind, refs, count) for kind, (refs, count) in plan.groups.items()}
        return [got[kind][i] for kind, i in plan.picks]
    return read


def typed_writer(plan: TypedPlan, get, put):
    """A function setting the plan's names from a sequence of values of their types, one ``put(kind, refs,
    values)`` per type (an array's element is written by writing the whole array, the other elements
    as ``get`` reads them)."""
    def write(values):
        for kind, (refs, count) in plan.groups.items():
            whole = plan.whole_values(kind, values, lambda: get(kind, refs, count))
            put(kind, refs, whole)
    return write
