"""Sphinx configuration of the tiltrotor_drake documentation (``python -m sphinx -W -b html docs OUT``)."""

import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "tiltrotor_drake"
author = "the tiltrotor_drake authors"
copyright = "the tiltrotor_drake authors, BSD-3-Clause"
try:
    from importlib.metadata import version as _version

    release = _version("tiltrotor_drake")
except Exception:  # noqa: BLE001 - building from a tree that is not installed
    release = "unknown"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "scenario_schema",
    "cli_reference",
]

# Command lines are shown as typed: "--help" stays two hyphens.
smartquotes = False

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "envelope_gap/*.py", "**/.ipynb_checkpoints"]

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# numpydoc-style docstrings (Parameters / Returns sections), read by napoleon.
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "show-inheritance": False}
# pydrake's documentation is not linked from here; its types in signatures are shown as written.
autodoc_mock_imports: list[str] = []

html_theme = "pydata_sphinx_theme"
html_title = "tiltrotor_drake"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
# A left sidebar only where a page has pages below it (the API, the design, and their pages).
_NAV = ["sidebar-nav-bs"]
_WITH_NAV = ["api", "api/running", "api/model", "api/systems", "api/control", "api/config", "design",
             "mpc_formulation", "envelope_gap/README"]
html_sidebars = {"**": [], **dict.fromkeys(_WITH_NAV, _NAV)}

# Docstrings are written for a terminal as much as for this site (docstring_text.py).
napoleon_use_ivar = True


def setup(app):
    from docstring_text import process_docstring

    app.connect("autodoc-process-docstring", process_docstring)


# Attribute names such as ``lower`` / ``upper`` exist on several classes; an ambiguous short reference
# in a docstring stays plain text instead of failing the build.
suppress_warnings = ["ref.python"]
