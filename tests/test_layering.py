"""DESIGN.md's one rule: the core imports numpy/scipy/numba only."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FORBIDDEN = ("dask", "distributed", "xarray", "zarr", "matplotlib")


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys\n{statement}\nprint(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout
    return {m.split(".")[0] for m in out.split()}


def test_core_imports_no_dask_xarray_zarr_or_matplotlib():
    stmt = ("import tbcstudy.core, tbcstudy.core.params, tbcstudy.core.vehicle, tbcstudy.core.model.scenario\n"
            "import pkgutil, importlib, tbcstudy.core as c\n"
            "for m in pkgutil.walk_packages(c.__path__, 'tbcstudy.core.'): importlib.import_module(m.name)\n"
            "from tbcstudy.core.model.scenario import load_scenario\n"
            "load_scenario('workflows/configs/sec44.toml').duration()")
    loaded = _loaded_after(stmt)
    assert not loaded & set(FORBIDDEN), f"tbcstudy.core loaded {sorted(loaded & set(FORBIDDEN))}"


def test_importing_tbcstudy_is_lazy():
    loaded = _loaded_after("import tbcstudy")
    assert not loaded & set(FORBIDDEN)


BELOW_PLOTS = ("core", "data", "stochastic", "study")


def test_study_stochastic_and_data_load_no_matplotlib():
    # DESIGN.md: only tbcstudy.plots draws; a study (or its report's tables and page) runs without matplotlib
    stmt = ("import pkgutil, importlib\n"
            "import tbcstudy.study, tbcstudy.stochastic, tbcstudy.data\n"
            "for pkg in (tbcstudy.study, tbcstudy.stochastic, tbcstudy.data):\n"
            "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'): importlib.import_module(m.name)\n"
            "import tbcstudy.study.report as r\n"
            "assert callable(r.make_report) and callable(r.figure_specs)")
    assert "matplotlib" not in _loaded_after(stmt)


def test_no_module_below_plots_imports_matplotlib_or_the_plots():
    import ast

    offenders = []
    for layer in BELOW_PLOTS:
        for path in sorted((ROOT / "tbcstudy" / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                offenders += [f"{path.relative_to(ROOT)}:{node.lineno} imports {n}" for n in names
                              if n.split(".")[0] == "matplotlib" or n.startswith("tbcstudy.plots")]
    assert not offenders, "\n".join(offenders)


# ---------------------------------------------------------------------------------------------------------------
# Every rule of DESIGN.md's layering, on the source (imports at any depth: module level, inside functions, and
# importlib.import_module("tbcstudy....") by name), and no import circle between tbcstudy modules.

STDLIB = set(sys.stdlib_module_names) | {"__future__"}
# layer -> (tbcstudy layers it may import, third-party top-level packages it may import)
LAYER_RULES = {
    "core": ({"core", "params", "_version"}, {"numpy", "scipy", "numba"}),
    "data": ({"core", "data", "params", "_version"}, {"numpy", "scipy", "numba", "xarray", "zarr"}),
    # stochastic: arrays / xarray; never the solver (checked on the modules below), never matplotlib
    "stochastic": ({"core", "stochastic", "params", "_version"}, {"numpy", "scipy", "xarray", "dask"}),
    # study: the default simulator is tbcstudy.api:simulate (the one-run facade over core and data)
    "study": ({"core", "data", "stochastic", "study", "params", "_version", "api"},
              {"numpy", "scipy", "xarray", "zarr", "dask", "distributed", "fsspec", "pandas"}),
    "plots": ({"core", "data", "stochastic", "study", "plots", "params", "_version"},
              {"numpy", "scipy", "matplotlib", "xarray"}),
}
SOLVER = ("tbcstudy.core.simulate", "tbcstudy.core.integrate", "tbcstudy.core.contact", "tbcstudy.core.structure")
# imports that break an optional dependency (matplotlib below the plots), each with a comment at its call site
OPTIONAL_IMPORTS = {
    ("tbcstudy/study/report.py", "tbcstudy.plots.report"),
    ("tbcstudy/study/compare.py", "tbcstudy.plots.compare"),
}
# third-party imports a layer may make only where the package is optional (a try/except ImportError with a comment)
OPTIONAL_THIRD_PARTY = {
    ("tbcstudy/core/jit.py", "threadpoolctl"),
}
# import circles being removed on other branches (the lead removes these marks when they merge): none is left
KNOWN_CIRCLES: list[set[str]] = []


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / "tbcstudy").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _imports(module: str, path: Path):
    """(imported dotted name, line, module path) of every import in the file, at any depth."""
    import ast

    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for a in node.names:
                sub = f"{base}.{a.name}"
                yield (sub if sub in MODULES else base), node.lineno
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module" and node.args
              and isinstance(node.args[0], ast.Constant) and str(node.args[0].value).startswith("tbcstudy")):
            yield str(node.args[0].value), node.lineno


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def test_every_layer_imports_only_what_design_md_allows():
    offenders = []
    for module, path in MODULES.items():
        parts = module.split(".")
        layer = parts[1] if len(parts) > 1 else ""
        if layer not in LAYER_RULES:
            continue
        own, third = LAYER_RULES[layer]
        lines = path.read_text(encoding="utf-8").splitlines()
        for name, line in _imports(module, path):
            top = name.split(".")[0]
            if top == "tbcstudy":
                target = name.split(".")[1] if "." in name else ""
                ok = target in own
                if layer == "stochastic" and name.startswith(SOLVER):
                    ok = False
                if not ok and (_rel(path), name) in OPTIONAL_IMPORTS:
                    ok = "#" in lines[line - 1] or lines[line - 2].lstrip().startswith("#")
                    if not ok:
                        offenders.append(f"{_rel(path)}:{line}: allow-listed import of {name} lacks its comment")
                        continue
                if not ok:
                    offenders.append(f"{_rel(path)}:{line}: {layer} imports {name}")
            elif (_rel(path), top) in OPTIONAL_THIRD_PARTY:
                if not lines[line - 2].lstrip().startswith("#"):
                    offenders.append(f"{_rel(path)}:{line}: optional import of {name} lacks its comment")
            elif top not in STDLIB and top not in third:
                offenders.append(f"{_rel(path)}:{line}: {layer} imports {name}")
    assert not offenders, "\n".join(offenders)


def test_matplotlib_is_imported_only_by_the_plots_and_the_cli_side():
    offenders = [f"{_rel(p)}:{line}" for m, p in MODULES.items() for name, line in _imports(m, p)
                 if name.split(".")[0] == "matplotlib" and m.split(".")[1] not in ("plots", "cli")]
    assert not offenders, offenders


def test_allow_listed_optional_imports_exist():
    # the allow-list cannot hide a rule: every entry must still be an import in its file
    found = {(_rel(p), name) for m, p in MODULES.items() for name, _ in _imports(m, p)}
    assert OPTIONAL_IMPORTS <= found, OPTIONAL_IMPORTS - found


def _circles() -> list[set[str]]:
    # the allow-listed optional imports (study -> plots by name, for matplotlib) are not edges: the plots import
    # the study's numbers (plots.compare -> study.compare), the study finds the drawing only when asked to draw
    graph = {m: {n for n, _ in _imports(m, p) if n in MODULES and n != m and (_rel(p), n) not in OPTIONAL_IMPORTS}
             for m, p in MODULES.items()}
    return _strongly_connected(graph)


def _strongly_connected(graph: dict[str, set[str]]) -> list[set[str]]:
    """The import circles of a graph (module -> modules it imports): its strongly connected components of more
    than one module (scipy's csgraph)."""
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    names = sorted(graph)
    pos = {n: i for i, n in enumerate(names)}
    edges = [(pos[a], pos[b]) for a in names for b in graph[a]]
    rows, cols = (list(x) for x in zip(*edges, strict=True)) if edges else ([], [])
    adjacency = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(adjacency, directed=True, connection="strong")
    groups: dict[int, set[str]] = {}
    for name, label in zip(names, labels, strict=True):
        groups.setdefault(int(label), set()).add(name)
    return [g for g in groups.values() if len(g) > 1]


def test_no_import_circle_between_tbcstudy_modules_counting_imports_inside_functions():
    circles = _circles()
    # a known circle may shrink (or vanish) as its branch lands; a new circle, or one that grew, fails
    new = [sorted(c) for c in circles if not any(c <= known for known in KNOWN_CIRCLES)]
    assert not new, "import circles: " + "; ".join(" <-> ".join(c) for c in new)


def test_the_circle_check_finds_a_circle_closed_by_an_import_inside_a_function(tmp_path):
    # not vacuous now that the package has no circle: the same reading of imports and the same search find one
    # that an import inside a function closes (a -> b at module level, b -> a in a function), and not a chain
    files = {"a": "from tbcfake.b import helper\n",
             "b": "def helper():\n    from tbcfake.a import thing\n\n    return thing\n",
             "c": "import tbcfake.a\n"}
    modules = {}
    for name, text in files.items():
        (tmp_path / f"{name}.py").write_text(text, encoding="utf-8")
        modules[f"tbcfake.{name}"] = tmp_path / f"{name}.py"
    graph = {m: {n for n, _ in _imports(m, p) if n in modules and n != m} for m, p in modules.items()}
    assert _strongly_connected(graph) == [{"tbcfake.a", "tbcfake.b"}]


def test_version_is_declared_once_in_a_leaf():
    from tbcstudy import _version

    assert _version.__version__ == __import__("tbcstudy").__version__
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert not list(_imports("tbcstudy._version", MODULES["tbcstudy._version"]))
