"""The manual in docs/: every command and option is documented, every page is reachable, and the README
stays a short pointer to it (issue: "The house by stage, and a manual", item 4)."""

import re
import shlex
import tomllib
from pathlib import Path

import click
import pytest

from eectl.cli import main

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
COMMANDS = sorted(main.commands)


def _page(name: str) -> str:
    return (DOCS / "commands" / f"{name}.md").read_text(encoding="utf-8")


def _toctree_entries(page: Path) -> set[Path]:
    """The documents a page's toctree directives name, as paths relative to docs/ without suffix."""
    found = set()
    for block in re.findall(r"```\{toctree\}\n(.*?)```", page.read_text(encoding="utf-8"), re.S):
        for line in block.splitlines():
            if line.strip() and not line.startswith(":"):
                found.add((page.parent / line.strip()).relative_to(DOCS))
    return found


def test_the_commands_are_the_documented_ones():
    # a command added to the CLI without a page fails here (sqlite-utils's test_docs does the same)
    assert COMMANDS == ["analyze", "export-urdf", "report", "robustness", "steer", "sweep"]
    assert sorted(p.stem for p in (DOCS / "commands").glob("*.md") if p.stem != "index") == COMMANDS


@pytest.mark.parametrize("name", COMMANDS)
def test_each_command_has_its_generated_reference(name):
    # sphinx-click renders the command's help and every option from the click object itself
    function = main.commands[name].callback.__name__
    assert f"```{{eval-rst}}\n.. click:: eectl.cli:{function}\n   :prog: eectl {name}\n```" in _page(name)
    assert getattr(__import__("eectl.cli", fromlist=[function]), function).name == name


@pytest.mark.parametrize("name", COMMANDS)
def test_each_option_is_described_in_the_prose(name):
    # beyond the generated reference, the page says what each option does
    flags = [
        flag
        for param in main.commands[name].params
        if isinstance(param, click.Option) and param.name != "help"
        for flag in param.opts
        if flag.startswith("--")
    ]
    assert flags
    page = _page(name)
    missing = [flag for flag in flags if not re.search(re.escape(flag) + r"(?![\w-])", page)]
    assert missing == []


def test_every_page_is_in_a_toctree():
    pages = {p.relative_to(DOCS).with_suffix("") for p in DOCS.rglob("*") if p.suffix in (".md", ".ipynb")}
    pages = {p for p in pages if p.parts[0] != "_build"}
    reachable = set().union(*(_toctree_entries(DOCS / f"{p}.md") for p in pages if (DOCS / f"{p}.md").is_file()))
    assert Path("index") in pages and Path("tutorial") in pages
    assert pages - {Path("index")} == reachable


def test_the_readme_opens_with_the_two_commands_and_points_to_the_manual():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert readme.startswith(
        "# eectl\n\n```sh\npip install -e '.[test]' && eectl analyze robots/ppr.toml\npytest\n```\n"
    )
    assert len(readme.splitlines()) <= 350
    assert "docs/" in readme and "python -m sphinx" in readme
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in ci


def test_the_tests_left_out_of_pytest_are_run_by_ci():
    """The README's `pytest` deselects the tests marked slow (pyproject.toml); `.ci/run` runs them after it."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["pytest"]["ini_options"]
    addopts = shlex.split(config["addopts"])
    assert addopts[addopts.index("-m") + 1] == "not slow"
    assert any(marker.startswith("slow:") for marker in config["markers"])
    steps = [line.strip() for line in (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    assert steps.index("pytest -m slow") == steps.index("pytest") + 1


def test_the_prose_names_no_numbered_history():
    # the project speaks of the product: dates or commits, never numbered periods of work
    texts = [ROOT / "README.md", ROOT / "benchmarks" / "README.md", *DOCS.rglob("*.md"), DOCS / "tutorial.ipynb"]
    for path in texts:
        if "_build" not in path.parts:
            assert not re.search(r"\bsessions?[- ]\d", path.read_text(encoding="utf-8"), re.I), path
