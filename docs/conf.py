"""Sphinx configuration of mol_drum's documentation site.

Build: ``pip install ".[docs]"`` then ``sphinx-build -W -b html docs docs/_build/html``.
The user guide is the Markdown pages of this folder (MyST), the API reference is generated
from the docstrings (autosummary + numpydoc), and the gallery runs ``examples/plot_*.py``.
"""

import importlib
import os
import pkgutil
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))                 # the package of this checkout, not an install
sys.path.insert(0, str(Path(__file__).parent))        # figure_scraper
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import mol_drum  # noqa: E402

project = "mol_drum"
author = "mol_drum authors"
copyright = "2026, mol_drum authors"
release = version = mol_drum.__version__

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip"]

# MyST: $...$ maths, heading anchors so that [text](page.md#section) links resolve.
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# API reference: one page per module (written by _api_pages below), each documenting only
# what the module defines, so that a name a layer re-exports is documented once, at home.
LAYERS = ["model", "numerics", "run", "io", "analysis", "batch", "inverse", "verification"]
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"                   # the numpydoc sections carry types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()
numpydoc_xref_param_type = False
# The layers' docstrings list their main names for autosummary by full dotted name (so that
# they read the same in help()); Sphinx warns that the name repeats the current module, then
# imports it by that full name, and the entry links to its home page as it should.
suppress_warnings = ["autosummary.import_cycle"]

# The gallery: every examples/plot_*.py is run at build time; its figures go into the page.
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "image_scrapers": ("figure_scraper",),     # docs/figure_scraper.py: bare Figures
}



_STARS = re.compile(r"([(,] ?)\*(?=\*?\w)")    # f(*args, **options): not emphasis


def _escape_bars(app, what, name, obj, options, lines):
    """Plain-text docstrings write |x| for an absolute value and f(**options) for a call,
    which reStructuredText reads as a substitution and as emphasis: escape the bars and
    stars outside literals, roles, maths and tables."""
    math_indent = None
    for i, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if math_indent is not None and (not stripped or indent > math_indent):
            continue
        math_indent = indent if stripped.startswith(".. math::") else None
        table_row = stripped.startswith(("+-", "+=")) or (stripped[:1] == "|" == stripped[-1:]
                                                        and len(stripped) > 1)
        if math_indent is not None or table_row:
            continue
        parts = re.split(r"(``.*?``|:?[\w:]*`[^`]*`_?)", line)
        lines[i] = "".join(p if "`" in p else _STARS.sub(r"\1\\*", p.replace("|", r"\|"))
                           for p in parts)


_OUTSIDE = re.compile(r"\[([^\]]+)\]\((\.\./[^)#\s]+\.md)(#[^)\s]*)?\)")


def _outside_links(app, docname, source):
    """A page's link to a Markdown file outside docs/ (the validation READMEs) becomes a
    download of that file; GitHub shows the page itself with the plain link."""
    source[0] = _OUTSIDE.sub(lambda m: f"{{download}}`{m[1]} <{m[2]}>`", source[0])


def _modules(package: str) -> list[str]:
    """The public submodules of a package, one level down (no _private, no __main__)."""
    module = importlib.import_module(package)
    if not hasattr(module, "__path__"):
        return []
    return [f"{package}.{info.name}" for info in pkgutil.iter_modules(module.__path__)
            if not info.name.startswith("_")]


def _api_pages(app):
    """docs/generated/<module>.rst for every public module of the layers: the module's
    docstring and members, and for a package a table of its modules. (autosummary's
    recursive mode takes a module for the function of the same name that its package
    re-exports, e.g. mol_drum.inverse.fit, and documents the function instead.)"""
    out = Path(app.srcdir) / "generated"
    out.mkdir(exist_ok=True)
    todo = [f"mol_drum.{layer}" for layer in LAYERS]
    while todo:
        name = todo.pop()
        subs = _modules(name)
        todo += subs
        text = [name.replace("_", r"\_"), "=" * (len(name) + name.count("_")), "",
                f".. automodule:: {name}", "   :members:", "   :ignore-module-all:",
                "   :show-inheritance:", ""]
        if subs:
            text += [".. rubric:: Modules", "", ".. list-table::", "   :widths: 30 70", ""]
            for sub in subs:
                doc = (importlib.import_module(sub).__doc__ or "").strip().split("\n\n")[0]
                doc = " ".join(doc.split())     # the whole first paragraph, on one line
                doc = doc[:-1] if doc.endswith("::") else doc
                line = [doc]
                _escape_bars(app, "module", sub, None, None, line)
                text += [f"   * - :mod:`{sub}`", f"     - {line[0]}"]
            text += ["", ".. toctree::", "   :hidden:", ""] + [f"   {sub}" for sub in subs]
        page = out / f"{name}.rst"
        new = "\n".join(text) + "\n"
        if not page.exists() or page.read_text() != new:
            page.write_text(new)


def setup(app):
    app.connect("builder-inited", _api_pages)
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("source-read", _outside_links)


html_theme = "pydata_sphinx_theme"
html_title = "mol_drum"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
