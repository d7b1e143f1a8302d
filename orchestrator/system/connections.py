"""``[[connections]]`` and ``[[initial]]`` of a scenario TOML file, read and checked.

A connection joins ``from`` (an output, "instance.variable") to ``to`` (an input), with an optional linear
transformation (to = factor * from + offset; Reals only). ``from`` may list several outputs: ``to`` is then
fed their sum (as OSP's Sum and VectorSum functions compute it), and takes no transformation.
"""
from __future__ import annotations

import math

from ..common.errors import ScenarioError


def check_keys(where, table, allowed, source):
    """ScenarioError unless ``table`` is a table whose keys are all ``allowed``, naming the unknown ones."""
    if not isinstance(table, dict):
        raise ScenarioError(f"{source}: {where} must be a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError(f"{source}: unknown key(s) {unknown} in {where}; allowed: {sorted(allowed)}")


def _end(value, key, i, end, source) -> str:
    if not isinstance(value, str) or "." not in value:
        raise ScenarioError(f"{source}: [[{key}]] #{i + 1}: '{end}' = {value!r} must be 'instance.variable'")
    return value


def read_pairs(raw, key, source) -> tuple:
    """((from, to), ...) of the array of tables ``[[key]]``, each holding ``from`` and ``to``."""
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: [[{key}]] must be an array of tables")
    out = []
    for i, item in enumerate(raw):
        check_keys(f"[[{key}]] #{i + 1}", item, ("from", "to"), source)
        out.append((_end(item.get("from"), key, i, "from", source), _end(item.get("to"), key, i, "to", source)))
    return tuple(out)


def read_connections(raw, source) -> tuple:
    """(pairs, {(from, to): (factor, offset)}, {to: (from, ...)}) of ``[[connections]]`` (module docstring); a
    summed input is one pair per term; an input fed twice is refused, naming both connections."""
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: [[connections]] must be an array of tables")
    pairs, transforms, sums, fed = [], {}, {}, {}
    for i, item in enumerate(raw):
        where = f"[[connections]] #{i + 1}"
        check_keys(where, item, ("from", "to", "factor", "offset"), source)
        to = _end(item.get("to"), "connections", i, "to", source)
        terms = item.get("from")
        if isinstance(terms, list):
            if len(terms) < 2 or "factor" in item or "offset" in item:
                raise ScenarioError(f"{source}: {where}: 'from' = {terms!r} lists the outputs whose sum feeds {to}: "
                                    f"two or more, and no factor or offset")
            terms = [_end(t, "connections", i, "from", source) for t in terms]
            sums[to] = tuple(terms)
        else:
            terms = [_end(terms, "connections", i, "from", source)]
        if to in fed:
            raise ScenarioError(f"{source}: {where}: {to} is already fed by [[connections]] #{fed[to] + 1}; "
                                f"to feed it a sum, list the outputs in one connection's 'from'")
        fed[to] = i
        pairs.extend((a, to) for a in terms)
        values = []
        for key, default in (("factor", 1.0), ("offset", 0.0)):
            value = item.get(key, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ScenarioError(f"{source}: {where}: {key} = {value!r} must be a finite number")
            values.append(float(value))
        if values != [1.0, 0.0]:
            transforms[terms[0], to] = tuple(values)
    return tuple(pairs), transforms, sums
