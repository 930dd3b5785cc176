"""Sphinx configuration of the drivetrain-workbench documentation (built by ``docs/build``)."""

import os

project = "drivetrain-workbench"
author = "the drivetrain-workbench authors"
copyright = "2026, " + author
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "gallery"]
html_theme = "alabaster"
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the docstrings give types and units
napoleon_numpy_docstring = True
napoleon_google_docstring = False
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "myst.xref_missing"]

SHORT = os.environ.get("WORKBENCH_DOCS_SHORT", "") not in ("", "0")
sphinx_gallery_conf = {
    "examples_dirs": "gallery",
    "gallery_dirs": "examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "reset_modules": ("matplotlib",),
}
