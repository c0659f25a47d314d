"""Algebraic loops: cycles of direct feedthrough through the connections and the components' ModelStructure
dependencies, which only an algorithm that iterates can solve (:mod:`ehsm.scenario.compat`)."""
from __future__ import annotations

from ehsm.scenario.components import Component
from ehsm.scenario.connections import Connection


def find_loops(components: dict[str, Component], connections: list[Connection]) -> list[list[str]]:
    """Cycles of direct feedthrough: strongly connected components (Tarjan) of the graph whose nodes are
    variables and whose edges are connections (output -> input) and ModelStructure dependencies
    (input -> output of the same component)."""
    graph: dict[str, list[str]] = {}
    for c in connections:
        graph.setdefault(str(c.src), []).append(str(c.dst))
    for comp in components.values():
        for o in comp.info.outputs():
            for i in comp.info.feedthrough(o):
                graph.setdefault(f"{comp.name}.{i}", []).append(f"{comp.name}.{o}")
    index, low, stack, on, loops = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        work = [(v, iter(graph.get(v, ())))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            node, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph.get(w, ()))))
                    break
                if w in on:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    scc = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        scc.append(w)
                        if w == node:
                            break
                    if len(scc) > 1:
                        loops.append(sorted(scc))

    for v in list(graph):
        if v not in index:
            strong(v)
    return loops
