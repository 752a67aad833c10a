"""Print the module graph of the package in numbers: modules per folder, import cycles, chains.

Usage: ``python scripts/module_graph.py`` (from the checkout, with the package importable).
Built on grimp, the import-graph library under import-linter; counts every import,
also those inside functions.
"""

from __future__ import annotations

import sys
from collections import Counter

import grimp

PACKAGES = ("pv_gait", "hexapod_sim")
#: The node processes' modules (the console scripts of the nodes).
NODES = ("hexapod_sim.sim_node", "hexapod_sim.mujoco_node", "pv_gait.ros.feature_detector_node",
         "pv_gait.ros.learner_node", "pv_gait.ros.recorder_node")


def strongly_connected(graph: grimp.ImportGraph) -> list[set[str]]:
    """The import cycles: strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(component)

    sys.setrecursionlimit(10_000)
    for v in sorted(graph.modules):
        if v not in index:
            visit(v)
    return out


def loaded_by(graph: grimp.ImportGraph, start: str) -> tuple[set[str], dict[str, tuple[str, ...]]]:
    """Every package module that importing ``start`` executes, with the shortest chain to each.

    Python runs a module's parent packages' ``__init__`` first, so their imports count too.
    """
    chains: dict[str, tuple[str, ...]] = {start: (start,)}
    frontier = [start]
    while frontier:
        nxt = []
        for module in frontier:
            parents = [module.rsplit(".", i)[0] for i in range(1, module.count(".") + 1)]
            for target in sorted(set(graph.find_modules_directly_imported_by(module)) | set(parents)):
                if target not in chains and target in graph.modules:
                    chains[target] = chains[module] + (target,)
                    nxt.append(target)
        frontier = nxt
    return set(chains) - {start}, chains


def folder(module: str) -> str:
    """The package a module lives in (its parent; a package counts as its own folder)."""
    return module.rsplit(".", 1)[0] if "." in module else module


def main() -> int:
    graph = grimp.build_graph(*PACKAGES, cache_dir=None)
    modules = sorted(m for m in graph.modules if not m.endswith("__init__"))
    packages = {m for m in modules if any(o.startswith(m + ".") for o in modules)}
    per_folder = Counter(folder(m) for m in modules if m not in packages)
    print(f"modules: {len(modules) - len(packages)} in {len(per_folder)} folders")
    for name, count in sorted(per_folder.items()):
        print(f"  {name + '/':28s} {count}")
    cycles = strongly_connected(graph)
    print(f"import cycles: {len(cycles)}" + "".join(f"\n  {len(c)} modules: {', '.join(sorted(c))}" for c in cycles))
    for node in NODES:
        if node not in graph.modules:
            continue
        loaded, chains = loaded_by(graph, node)
        longest = max(chains.values(), key=len)
        learners = sorted(m for m in loaded if ".learners" in m)
        print(f"{node}: loads {len(loaded)} package modules ({len(learners)} of them learners); longest import chain "
              f"{len(longest) - 1} hops: {' -> '.join(longest)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
