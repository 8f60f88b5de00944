"""Sphinx configuration of the drivengas documentation.

Build: ``.venv/bin/sphinx-build -W -b html docs docs/_build/html`` (warnings are
errors).  The reference pages are generated from the code at build time: the
command line from the Typer app (Typer's own Markdown generator), the configuration keys from
``drivengas.config.KEYS`` (``_ext/drivengas_docs.py``) and the Python API by
autodoc with numpydoc.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

import drivengas  # noqa: E402

project = "drivengas"
author = "drivengas developers"
copyright = "drivengas developers, MIT licence"
version = release = drivengas.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "drivengas_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
templates_path: list[str] = []

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "none"
autodoc_mock_imports: list[str] = []
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "furo"
html_title = f"drivengas {release}"
html_static_path = ["_static"]
