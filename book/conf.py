"""Sphinx configuration of the course book (``make book``; see book/README.md).

The source folder is the repository root (``sphinx-build -c book . book/_build/html``): the book reads the
notebooks and docs where they are. What it reads, the report wiring and the bibliography come from
``book/navlab_book.py``, which the build script and the tests share.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # conf.py's own folder, for navlab_book

import navlab_book  # noqa: E402

from navlab.nbexec import patch_output_widget_sync  # noqa: E402

# MyST-NB executes the chapters with nbclient in this process: without the patch a figure drawn inside a widget's
# Output (notebook 01's ε panel) can hang the build (navlab.nbexec says why)
patch_output_widget_sync()

project = "navlab"
author = "the navlab authors"
copyright = "the navlab authors, MIT licence"

# --- what the book reads ------------------------------------------------------------------------------
root_doc = "book/index"
include_patterns = navlab_book.source_patterns()
exclude_patterns = list(navlab_book.EXCLUDED)

extensions = ["myst_nb", "sphinxcontrib.bibtex"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3  # [text](other.md#a-heading) resolves to the heading's anchor

# --- strictness: sphinx-build runs with -W -n --keep-going (navlab_book.sphinx_command) ----------------
nitpicky = True

# --- execution: the chapters run during the build, at $NAVLAB_BUDGET (the build script sets it) --------
nb_execution_mode = "force"  # notebooks are committed without outputs: always execute
nb_execution_timeout = navlab_book.DEFAULT_CELL_TIMEOUT  # per cell; the build passes -D nb_execution_timeout=...
# A cell error is a warning that carries the cell's traceback (show_tb), which -W turns into a failed build,
# listed with any other problem. (raise_on_error=True would fail it too, but as a Sphinx crash that names only
# the notebook's path and puts the traceback in a temporary file.)
nb_execution_raise_on_error = False
nb_execution_show_tb = True
nb_execution_in_temp = False  # each notebook runs with its own folder (notebooks/) as its working directory
nb_execution_excludepatterns = [navlab_book.STUDENT_ASSIGNMENTS]  # student copies: blanks to fill, not run
nb_merge_streams = True

# --- citations: every study's citation.json as BibTeX, cited by study name ---------------------------
# (sphinxcontrib-bibtex reads bibtex_bibfiles relative to this folder, book/)
bibtex_bibfiles = [navlab_book.write_bibliography(navlab_book.BUILD / "navlab.bib").relative_to(navlab_book.BOOK).as_posix()]
bibtex_default_style = "unsrt"

# --- HTML ---------------------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_title = "navlab: reinforcement learning for autonomous navigation"
html_theme_options = {
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "use_download_button": False,  # would offer the executed .ipynb; the repository holds the notebooks
}
html_show_sourcelink = False
html_copy_source = False  # no _sources/ copy of every page: the repository holds them
html_last_updated_fmt = None


def setup(app):
    navlab_book.setup_sphinx(app)
