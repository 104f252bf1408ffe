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


def _literal_bars(app, what, name, obj, options, lines):
    """Docstrings write norms as |u_i|, which reStructuredText would read as substitutions."""
    lines[:] = [re.sub(r"(?<!\\)\|", r"\\|", line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _literal_bars, priority=600)
