"""Static code metrics of the tbcstudy package (issue 13: measure before and after).

Prints ``name: value unit`` lines:

- the ten largest functions (source lines, ``file:function``; nested functions count on their own and in their parent),
- the largest argument count of a numba-jitted function and how many have more than 12 arguments,
- the import circles between tbcstudy modules, counting imports inside functions (strongly connected components of
  the module graph; each listed with one cycle through it),
- the number of ``params.get`` call sites on the parameter library,
- the number of modules holding a standard-gravity literal (9.80665 or 9.81).

Only the source is read (``ast``); nothing is imported, so the script runs in a second and on any checkout:
``python workflows/code_metrics.py [PACKAGE_DIR]``.
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
JIT_NAMES = {"njit", "jit", "generated_jit"}
GRAVITY_LITERALS = (9.80665, 9.81)
ARG_LIMIT = 12


def _modules(pkg_dir: Path) -> dict[str, Path]:
    """Dotted module name -> path for every ``.py`` file of the package."""
    out = {}
    for path in sorted(pkg_dir.rglob("*.py")):
        parts = list(path.relative_to(pkg_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _functions(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node


def _is_jitted(fn: ast.FunctionDef) -> bool:
    for dec in fn.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        name = target.attr if isinstance(target, ast.Attribute) else getattr(target, "id", "")
        if name in JIT_NAMES:
            return True
    return False


def _n_args(fn: ast.FunctionDef) -> int:
    a = fn.args
    return len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)


def _resolve(module: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base if is_pkg else base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _import_graph(mods: dict[str, Path], trees: dict[str, ast.AST]) -> dict[str, set[str]]:
    """module -> tbcstudy modules it imports, at any depth of its body (function-level imports included).

    ``from pkg import name`` is an edge to ``pkg.name`` when that is a module, else to ``pkg``; the implicit import
    of parent packages is not an edge (it would make every package ``__init__`` that re-exports a circle).
    """
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, tree in trees.items():
        is_pkg = mods[mod].name == "__init__.py"
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_pkg, node)
                for a in node.names:
                    sub = f"{base}.{a.name}"
                    targets.append(sub if sub in mods else base)
            for t in targets:
                while t and t not in mods:  # `import a.b.c` of a non-module attribute path: its longest module
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    graph[mod].add(t)
    return graph


def _sccs(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one member, each sorted (scipy's csgraph)."""
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    names = sorted(graph)
    pos = {n: i for i, n in enumerate(names)}
    pairs = [(pos[a], pos[b]) for a in names for b in graph[a] if b in pos]
    rows, cols = (list(x) for x in zip(*pairs, strict=True)) if pairs else ([], [])
    adjacency = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    groups: dict[int, list[str]] = {}
    for name, label in zip(names, labels, strict=True):
        groups.setdefault(int(label), []).append(name)
    return sorted(sorted(g) for g in groups.values() if len(g) > 1)


def _one_cycle(graph: dict[str, set[str]], comp: list[str]) -> list[str]:
    """A shortest cycle through the component's first member (breadth-first inside the component)."""
    start, members = comp[0], set(comp)
    prev = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v] & members):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if w not in prev:
                prev[w] = v
                queue.append(w)
    return comp


def _binds_library(tree: ast.AST) -> bool:
    """Whether the module binds the name ``params`` to ``tbcstudy.core.params`` (not a local dict of that name)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and any(a.name == "params" and (a.asname or "params") == "params"
                                                    for a in node.names):
            if (node.module or "").endswith("core") or node.level:
                return True
        if isinstance(node, ast.Import) and any(a.name.endswith("core.params") and a.asname == "params"
                                                for a in node.names):
            return True
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("package", nargs="?", default=str(ROOT / "tbcstudy"))
    args = ap.parse_args(argv)
    pkg_dir = Path(args.package).resolve()
    mods = _modules(pkg_dir)
    trees = {m: ast.parse(p.read_text(encoding="utf-8"), filename=str(p)) for m, p in mods.items()}

    def rel(m: str) -> str:
        return str(mods[m].relative_to(pkg_dir.parent))

    sizes, jitted = [], []
    for m, tree in trees.items():
        for fn in _functions(tree):
            sizes.append((fn.end_lineno - fn.lineno + 1, f"{rel(m)}:{fn.name}"))
            if _is_jitted(fn):
                jitted.append((_n_args(fn), f"{rel(m)}:{fn.name}"))
    sizes.sort(key=lambda t: (-t[0], t[1]))
    for i, (n, where) in enumerate(sizes[:10], 1):
        print(f"largest_function_{i}: {n} lines {where}")

    jitted.sort(key=lambda t: (-t[0], t[1]))
    if jitted:
        print(f"max_jit_kernel_args: {jitted[0][0]} args {jitted[0][1]}")
    print(f"jit_functions: {len(jitted)} functions")
    print(f"jit_functions_over_{ARG_LIMIT}_args: {sum(n > ARG_LIMIT for n, _ in jitted)} functions")

    graph = _import_graph(mods, trees)
    comps = _sccs(graph)
    print(f"import_circles: {len(comps)} circles")
    for i, comp in enumerate(comps, 1):
        print(f"import_circle_{i}: {len(comp)} modules {' -> '.join(_one_cycle(graph, comp))}"
              f" (members: {', '.join(comp)})")

    n_get = 0
    for tree in trees.values():
        if not _binds_library(tree):
            continue
        n_get += sum(isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and n.func.attr == "get"
                     and isinstance(n.func.value, ast.Name) and n.func.value.id == "params" for n in ast.walk(tree))
    print(f"params_get_call_sites: {n_get} calls")

    g_mods = sorted(rel(m) for m, tree in trees.items()
                    if any(isinstance(n, ast.Constant) and isinstance(n.value, float) and n.value in GRAVITY_LITERALS
                           for n in ast.walk(tree)))
    print(f"modules_with_gravity_literal: {len(g_mods)} modules ({', '.join(g_mods)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
