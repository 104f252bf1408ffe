"""The package's layout: one folder per stage of the pipeline, each stage importing only itself and
the stages upstream, no import circle, no private name imported across modules, no module over
MAX_LINES lines but the listed exceptions, and the version written in eectl/version.py alone.

Read from the source with ast, imports inside functions included.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "eectl"

#: The stages in pipeline order, each as the module paths (inside eectl/) it holds: robot file ->
#: model -> analysis -> plan -> studies -> report, on the foundation and the documents' store.
STAGES = (
    ("foundation", ("version", "errors", "limits", "options", "defaults")),
    ("store", ("store",)),
    ("model", ("model",)),
    ("analysis", ("analysis",)),
    ("steering", ("steering",)),
    ("pipeline", ("pipeline",)),
    ("studies", ("studies",)),
    ("reporting", ("reporting",)),
    ("interface", ("cli", "__init__", "__main__")),
)

MAX_LINES = 800
#: Modules allowed over MAX_LINES, with the reason.
LONG_MODULES = {}


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name inside eectl (``store.cache``; a package by its
    folder's name, ``store``; the facade as ``__init__``)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _stage(name: str) -> int:
    """The index in STAGES of the module ``name``."""
    for index, (_, members) in enumerate(STAGES):
        if any(name == m or name.startswith(m + ".") for m in members):
            return index
    raise AssertionError(f"eectl/{name}: in no stage of STAGES")


def _imports(name: str) -> list[tuple[str, int, list[str]]]:
    """(module imported, line, names) of every import of eectl's own modules in module ``name``,
    those inside functions included; ``from eectl.store import cache`` imports ``store.cache``."""
    path = MODULES[name]
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(a.name, node.lineno, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the module's own package
                base = ".".join(["eectl", *package[: len(package) - node.level + 1], *([base] if base else [])])
            for alias in node.names:
                module = f"{base}.{alias.name}"  # a module, or a name in module ``base``
                found.append((module if module[len("eectl.") :] in MODULES else base, node.lineno, [alias.name]))
    own = []
    for target, line, names in found:
        if target == "eectl" or target.startswith("eectl."):
            inside = target[len("eectl.") :] if target != "eectl" else "__init__"
            own.append((inside, line, names))
    return own


@pytest.mark.parametrize("name", sorted(MODULES))
def test_every_module_is_in_a_stage(name):
    _stage(name)


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_imports_a_later_stage(name):
    later = [
        f"eectl/{MODULES[name].relative_to(PACKAGE)}:{line} imports eectl.{target} ({STAGES[_stage(target)][0]})"
        for target, line, _ in _imports(name)
        if _stage(target) > _stage(name)
    ]
    assert not later, f"{STAGES[_stage(name)][0]} imports downstream: {later}"


def test_no_import_circle():
    graph = {name: {t for t, _, _ in _imports(name) if t != name and t in MODULES} for name in MODULES}
    state, circles = {}, []

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                circles.append(path[path.index(nxt) :] + [nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not circles, f"import circles: {circles}"


def test_no_private_name_is_imported_from_another_module():
    private = [
        f"eectl/{MODULES[name].relative_to(PACKAGE)}:{line} imports {n} from eectl.{target}"
        for name in MODULES
        for target, line, names in _imports(name)
        for n in names
        if n.startswith("_") and not n.startswith("__")
    ]
    assert not private, private


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_is_over_the_line_limit(name):
    lines = len(MODULES[name].read_text(encoding="utf-8").splitlines())
    if name in LONG_MODULES:
        assert lines > MAX_LINES, f"eectl.{name} is {lines} lines now: take it off LONG_MODULES"
    else:
        assert lines <= MAX_LINES, f"eectl/{MODULES[name].relative_to(PACKAGE)} is {lines} lines (> {MAX_LINES})"


def test_the_version_is_written_in_version_py_alone():
    written = [
        name
        for name, path in MODULES.items()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets)
    ]
    assert written == ["version"]
    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "eectl.version.__version__"}
    import eectl
    from eectl.version import __version__

    assert eectl.__version__ == __version__


def test_every_package_is_installed():
    """pyproject.toml lists every folder of the package (a missing one is left out of the wheel)."""
    project = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text(encoding="utf-8"))
    folders = {"eectl." + ".".join(p.parent.relative_to(PACKAGE).parts) for p in PACKAGE.rglob("__init__.py")}
    assert {f.rstrip(".") for f in folders} | {"eectl.templates"} == set(project["tool"]["setuptools"]["packages"])


def test_every_import_inside_a_function_says_why():
    """An import is at the module's top unless it must wait (a cache hit that must not import sympy,
    a heavy library off a cheap path): then a comment on it, or on the line above its block, says why."""
    silent = []
    for path in MODULES.values():
        lines = path.read_text(encoding="utf-8").splitlines()
        tree = ast.parse("\n".join(lines))
        inner = {
            node.lineno: node.end_lineno
            for function in ast.walk(tree)
            if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef)
            for node in ast.walk(function)
            if isinstance(node, ast.Import | ast.ImportFrom)
        }
        for line, end in sorted(inner.items()):
            block = line
            while any(e == block - 1 for e in inner.values()):  # the first import of its block
                block = next(s for s, e in inner.items() if e == block - 1)
            said = lines[block - 2].strip().startswith("#") or any("#" in lines[i - 1] for i in range(line, end + 1))
            if not said:
                silent.append(f"eectl/{path.relative_to(PACKAGE)}:{line}")
    assert not silent, f"imports inside functions without a reason: {silent}"
