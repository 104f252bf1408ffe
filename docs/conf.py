"""Sphinx configuration of the eectl manual (built by .ci/run with -W: warnings are errors)."""

import re

import eectl

project = "eectl"
author = "the eectl authors"
copyright = "2026, the eectl authors"
release = version = eectl.__version__

extensions = [
    "myst_nb",  # MyST prose and the executed tutorial notebook
    "numpydoc",  # the API reference from the numpydoc docstrings
    "sphinx.ext.autodoc",
    "sphinx_click",  # the command reference from the click commands
]

exclude_patterns = ["_build", "**.ipynb_checkpoints", "jupyter_execute"]
myst_heading_anchors = 3

# The tutorial runs eectl when the manual is built (with a cache of its own, set in the notebook).
nb_execution_mode = "force"
nb_execution_timeout = 300
nb_execution_raise_on_error = True

numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_member_order = "bysource"

html_theme = "alabaster"
html_title = f"eectl {release}"
html_static_path = []


def _literal(line: str) -> str:
    """Norms written |u_i| and globs *.toml, as help texts and docstrings write them, kept literal
    (reStructuredText reads them as substitutions and emphasis); line blocks ("| ") and directives stay."""
    block = re.match(r"\s*\| ", line)
    head, rest = (line[: block.end()], line[block.end() :]) if block else ("", line)
    if rest.lstrip().startswith((".. ", ":")):
        return line
    return head + re.sub(r"(?<!\\)([|*])", r"\\\1", rest)


def _literal_lines(app, *args):
    lines = args[-1]
    lines[:] = [_literal(line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _literal_lines, priority=600)
    for part in ("description", "options", "arguments", "epilog"):
        app.connect(f"sphinx-click-process-{part}", _literal_lines)
