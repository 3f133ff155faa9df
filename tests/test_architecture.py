"""Layering: models/ knows physics only, ocp/ knows transcription only."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = {"models": {"ocp", "gaits", "biped"}, "ocp": {"models", "gaits", "biped"},
             "biped_fileio": {"models", "ocp", "gaits", "biped"}}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_layering(package):
    for path in (ROOT / package).rglob("*.py"):
        bad = imported_packages(path) & FORBIDDEN[package]
        assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


def test_modules_stay_small():
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            n = len(path.read_text().splitlines())
            assert n <= 500, f"{path.relative_to(ROOT)} has {n} lines"


def test_nothing_depends_on_shared_folder():
    for path in ROOT.rglob("*.py"):
        if ".venv" in path.parts or path == Path(__file__).resolve():
            continue
        assert "../shared" not in path.read_text(), path


# ------------------------------------------------------------------ the import graph
PACKAGES = ("biped_fileio", "models", "ocp", "gaits", "biped")


def module_name(path: Path) -> str:
    """The dotted module name of a project file (``gaits/solve.py`` → ``gaits.solve``)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """Every project module that ``name`` imports, at any depth of its code (functions too).

    ``from a.b import c`` counts as importing ``a.b.c`` when that is a module, else ``a.b``;
    a relative import is resolved against the module's package.
    """
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in known and t != name}
    return out


def import_graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(name, path, set(modules)) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_cycle_finder_finds_a_cycle_added_on_purpose():
    """The finder itself: a project graph with one extra edge closing a loop has a cycle."""
    graph = import_graph()
    a, b = "gaits.contacts", "models.kinematics"
    assert a in graph and b in graph
    assert b not in graph[a] or a not in graph[b]
    graph = {k: set(v) for k, v in graph.items()}
    graph[a].add(b)
    graph[b].add(a)
    assert any(a in c and b in c for c in cycles(graph))
    assert cycles({"x": {"y"}, "y": {"z"}, "z": {"x"}, "w": {"x"}}) == [["x", "y", "z"]]


def test_no_import_cycle_counting_imports_inside_functions():
    found = cycles(import_graph())
    assert not found, "import cycles: " + "; ".join(" ↔ ".join(c) for c in found)


# ------------------------------------------------------------------ sizes and privates
MAX_FUNCTION_LINES = 60
MAX_MODULES_PER_PACKAGE = 8


def test_functions_stay_short():
    """Every function (its decorators and docstring included) spans at most 60 lines."""
    long = []
    for name, path in project_modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{name}.{node.name} ({n} lines)")
    assert not long, "functions over 60 lines: " + ", ".join(long)


def test_packages_are_rooms_of_a_few_modules():
    """No package of ``biped`` holds more than 8 modules directly (__init__ and __main__ not
    counted), and every package says in its docstring what lives there."""
    for pkg in PACKAGES:
        for folder in [ROOT / pkg, *[p.parent for p in (ROOT / pkg).rglob("*/__init__.py")]]:
            doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text()))
            assert doc, f"{folder.relative_to(ROOT)}/__init__.py has no docstring"
            if pkg != "biped":
                continue
            modules = [p for p in folder.glob("*.py") if p.name not in ("__init__.py", "__main__.py")]
            assert len(modules) <= MAX_MODULES_PER_PACKAGE, f"{folder.relative_to(ROOT)}: {len(modules)} modules"


def test_no_private_name_is_imported_from_another_module():
    """``from x import _y`` and ``import x._y`` cross a module's privacy; neither is allowed."""
    bad = []
    for name, path in project_modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                modules = [node.module or ""]
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                modules, names = [a.name for a in node.names], []
            else:
                continue
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            private += [m for m in modules if any(part.startswith("_") and not part.startswith("__")
                                                  for part in m.split("."))]
            if private:
                bad.append(f"{name}: {private}")
    assert not bad, "private names imported: " + "; ".join(bad)
