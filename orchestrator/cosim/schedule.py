"""The order of one communication point, from what the FMUs declare (no FMI calls here: plain data).

Each FMU's outputs depend on some of its inputs (ModelStructure; an output that lists no
dependencies depends on every input). At a communication point t_k:

1. every output that depends on no fed input (connected, or from an input file) is final
   right after the step, so it is read first;
2. the rest follow the direct-feedthrough graph: an input is set once each of its sources is
   final, an output is read once each input it depends on is set (a topological order of the
   graph output -> input (connections) -> output (dependencies), the scenario's order of the
   FMUs breaking ties, inputs before outputs);
3. a cycle of that graph is an algebraic loop: its inputs and outputs are swept in that order
   again and again until the outputs stop changing (:class:`Loop`, solved by the master).

With no loop and the FMUs listed in dependency order this is the plain Gauss-Seidel sweep:
outputs without feedthrough first, then each FMU's inputs set in turn, with its direct
feedthrough outputs read right after.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Member:
    """What the plan needs of one FMU: its fed inputs, its outputs and their dependencies."""

    name: str
    inputs: tuple            #: fed inputs (connected or from a file), in wiring order
    outputs: tuple           #: every output
    dependencies: dict       #: output -> set of inputs it depends on, or None for every input
    declares: bool = True    #: False when the FMU lists no dependencies at all (each output then depends on each input)


@dataclass(frozen=True)
class Op:
    """Set some inputs of one FMU (``write``) or read some of its outputs (``read``)."""

    kind: str                #: "write" or "read"
    member: int              #: index into the members
    names: tuple


@dataclass
class Loop:
    """An algebraic loop: ``ops`` swept until the outputs they read stop changing."""

    ops: list
    cycle: list              #: the connections around one cycle: [(from "inst.var", to "inst.var"), ...]
    members: tuple           #: indices of the FMUs in the loop
    undeclared: tuple = ()   #: names of loop FMUs that declare no dependencies

    def describe(self) -> str:
        """``controller.tau -> plant.tau ... plant.theta -> controller.theta (...)`` (vectors by their name)."""
        hops = []
        for a, b in self.cycle:
            hop = f"{_vector(a)} -> {_vector(b)}"
            if not hops or hops[-1] != hop:
                hops.append(hop)
        if len(hops) > 1 and hops[0] == hops[-1]:
            hops.pop()
        why = ""
        if self.undeclared:
            who = self.undeclared[0] + " declares" if len(self.undeclared) == 1 else \
                ", ".join(self.undeclared[:-1]) + f" and {self.undeclared[-1]} declare"
            why = f" ({who} no output dependencies: each output taken to depend on each input)"
        return " ... ".join(hops) + why


@dataclass
class Plan:
    first: list = field(default_factory=list)     #: [Op("read", member, outputs without fed inputs)]
    ops: list = field(default_factory=list)       #: Op and Loop, in order
    loops: list = field(default_factory=list)     #: every Loop of ops


def _vector(name: str) -> str:
    base = name.rsplit("[", 1)[0] if name.endswith("]") else name
    return base


def plan(members: list, sources: dict) -> Plan:
    """The order of a communication point. ``sources``: {(member index, input): [(member index, output), ...]}
    for connected inputs, the outputs each is computed from (one, or a sum's terms; an input fed from a file has
    no entry: it is always ready)."""
    fed = []        # per member: the outputs that depend on a fed input
    for m in members:
        ins = set(m.inputs)
        fed.append([o for o in m.outputs if ins and (m.dependencies.get(o) is None or m.dependencies[o] & ins)])
    result = Plan()
    for i, m in enumerate(members):
        free = [o for o in m.outputs if o not in set(fed[i])]
        if free:
            result.first.append(Op("read", i, tuple(free)))
    nodes, edges = _graph(members, sources, fed)
    components = _strongly_connected(nodes, edges)
    for component in _topological(components, edges, nodes):
        if len(component) == 1 and component[0] not in edges.get(component[0], ()):
            _append(result.ops, Op(*_op_of(component[0])))
            continue
        loop = _loop(component, edges, members)
        result.ops.append(loop)
        result.loops.append(loop)
    return result


def _op_of(node) -> tuple:
    kind, member, name = node
    return ("write" if kind == 0 else "read", member, (name,))


def _append(ops: list, op: Op) -> None:
    """Add ``op``, merged into the previous one when that is the same kind on the same FMU."""
    last = ops[-1] if ops else None
    if isinstance(last, Op) and last.kind == op.kind and last.member == op.member:
        ops[-1] = Op(op.kind, op.member, last.names + op.names)
    else:
        ops.append(op)


def _graph(members, sources, fed):
    """Nodes (kind 0 input / 1 output, member, name), sorted by the tie-break order; edges node -> [nodes]."""
    nodes, edges = [], {}
    fed_set = [set(f) for f in fed]
    for i, m in enumerate(members):
        for position, name in enumerate(m.inputs):
            nodes.append((0, i, name))
        for name in fed[i]:
            nodes.append((1, i, name))
    order = {node: n for n, node in enumerate(sorted(nodes, key=lambda x: (x[1], x[0])))}
    for i, m in enumerate(members):
        for name in m.inputs:
            for src in sources.get((i, name), ()):
                if src[1] in fed_set[src[0]]:
                    edges.setdefault((1, src[0], src[1]), []).append((0, i, name))
        for out in fed[i]:
            deps = m.dependencies.get(out)
            for name in m.inputs if deps is None else [x for x in m.inputs if x in deps]:
                edges.setdefault((0, i, name), []).append((1, i, out))
    return sorted(nodes, key=order.get), edges


def _strongly_connected(nodes, edges) -> list:
    """Tarjan's strongly connected components (iterative), each a list of nodes in ``nodes`` order."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    rank = {node: n for n, node in enumerate(nodes)}
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(edges.get(root, ())))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges.get(child, ()))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    x = stack.pop()
                    on_stack.discard(x)
                    component.append(x)
                    if x == node:
                        break
                out.append(sorted(component, key=rank.get))
    return out


def _topological(components, edges, nodes) -> list:
    """The components in dependency order; among the ready ones, the one whose first node comes first
    (scenario order of the FMUs, inputs before outputs, wiring order)."""
    rank = {node: n for n, node in enumerate(nodes)}
    owner = {node: c for c, component in enumerate(components) for node in component}
    after, waiting = {}, [0] * len(components)
    for c, component in enumerate(components):
        targets = {owner[t] for node in component for t in edges.get(node, ()) if owner[t] != c}
        after[c] = targets
        for t in targets:
            waiting[t] += 1
    ready = [(rank[components[c][0]], c) for c in range(len(components)) if not waiting[c]]
    heapq.heapify(ready)
    order = []
    while ready:
        _, c = heapq.heappop(ready)
        order.append(components[c])
        for t in after[c]:
            waiting[t] -= 1
            if not waiting[t]:
                heapq.heappush(ready, (rank[components[t][0]], t))
    return order


def _loop(component, edges, members) -> Loop:
    ops = []
    for node in component:
        _append(ops, Op(*_op_of(node)))
    inside = set(component)
    cycle = _cycle(component[0], edges, inside)
    hops = [(f"{members[a[1]].name}.{a[2]}", f"{members[b[1]].name}.{b[2]}")
            for a, b in zip(cycle, cycle[1:] + cycle[:1]) if a[0] == 1 and b[0] == 0]
    involved = tuple(sorted({node[1] for node in component}))
    undeclared = tuple(members[i].name for i in involved if not members[i].declares)
    return Loop(ops, hops, involved, undeclared)


def _cycle(start, edges, inside) -> list:
    """One cycle through ``start`` inside the component (breadth-first: the shortest)."""
    previous, frontier = {start: None}, [start]
    while frontier:
        nxt = []
        for node in frontier:
            for child in edges.get(node, ()):
                if child == start:
                    path = [node]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    return path[::-1]
                if child in inside and child not in previous:
                    previous[child] = node
                    nxt.append(child)
        frontier = nxt
    return [start]
