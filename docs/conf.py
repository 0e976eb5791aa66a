"""Sphinx configuration of mol_drum's documentation site.

Build: ``pip install ".[docs]"`` then ``sphinx-build -W -n -b html docs docs/_build/html``
(``-n`` is ``nitpicky``, set below too: every cross-reference must resolve).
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

# Every reference must resolve (a :func:`name` that does not link is a warning, an error
# under -W). mol_drum's own names resolve at their home (see _resolve below). Other
# packages' names cannot: intersphinx fetches numpy's, scipy's, matplotlib's and Python's
# inventories (objects.inv) over the network when the site is built, and the machines that
# build it have none beyond package registries, whose packages ship no inventory. So
# intersphinx stays off, and external names are plain text:
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|scipy|matplotlib|distributed|dask|concurrent|abc|dataclasses|time|"
               r"pathlib|os|typing|collections)(\..*)?"),
    # a private name (``_stats``, ``mol_drum.io._hidden``) has no page, by design
    (r"py:.*", r"(.*\.)?_[a-zA-Z]\w*"),
]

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


#: The kinds of documented object each role may name.
_KINDS = {"func": {"function", "method", "classmethod", "staticmethod"},
          "meth": {"method", "classmethod", "staticmethod", "function", "property"},
          "class": {"class", "exception"}, "exc": {"exception", "class"},
          "data": {"data", "attribute"}, "attr": {"attribute", "property", "data"},
          "mod": {"module"}}


def _object(target: str):
    """The object that the dotted mol_drum name ``target`` is, or None."""
    parts = target.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for part in parts[i:]:
            if not hasattr(obj, part):
                return None
            obj = getattr(obj, part)
        return obj
    return None


def _documented(objects, target: str) -> str | None:
    """The documented full name of the object that ``mol_drum.…`` name ``target`` is: a
    module, class or function at its home, a member under its class's home, a constant
    at the deepest module that holds it (or that module, when the constant has no entry)."""
    parts = target.split(".")
    for i in range(len(parts), 1, -1):
        obj = _object(".".join(parts[:i]))
        if isinstance(obj, type(sys)):
            home = obj.__name__
        elif isinstance(obj, type) or callable(obj) and hasattr(obj, "__qualname__"):
            home = f"{obj.__module__}.{obj.__qualname__}"
        else:
            continue
        name = ".".join([home, *parts[i:]])
        if name in objects:
            return name
        owner = home if i < len(parts) else home.rpartition(".")[0]
        if owner in objects and objects[owner].objtype == "class":
            return owner            # an undocumented member: its class
        break
    obj, last = _object(target), parts[-1]
    holders = [n for n, o in objects.items() if obj is not None and o.objtype == "module"
               and getattr(sys.modules.get(n), last, None) is obj]
    if isinstance(obj, type(sys)) and obj.__name__ not in objects:
        # a module under a short name (mol_drum.plot is io.plot): the module it stars in
        holders = [n for n in objects if objects[n].objtype == "module"
                   and getattr(obj, "__all__", None) is getattr(sys.modules.get(n),
                                                                "__all__", False)]
    if not holders:
        return None
    # an undocumented constant: the module that assigns it (else the deepest holding it)
    home = max(holders, key=lambda n: (_assigns(sys.modules[n], last), len(n)))
    return f"{home}.{last}" if f"{home}.{last}" in objects else home


def _assigns(module, name: str) -> bool:
    """``module``'s source assigns ``name`` at its top level (``NAME = ...``)."""
    path = getattr(module, "__file__", None)
    return bool(path and re.search(rf"^{re.escape(name)}\s*(:[^=\n]*)?=", Path(path).read_text(),
                                   re.M))


def _home(env, target: str, role: str, module: str | None, cls: str | None) -> str | None:
    """The documented full name that a mol_drum reference means, or None.

    A name re-exported by a front page (``mol_drum.solve``, ``mol_drum.SCHEMES``) is
    documented once, at its home (``mol_drum.run.solve.solve``). A short name (``Result``,
    ``Scene.paper``) is the documented object of that name and kind in the current class or
    module, the package's front-door name (``solve``: ``mol_drum.solve``), or the one
    object of that name. A name that two objects share stays unresolved (a warning).
    """
    objects = env.get_domain("py").objects
    if target.startswith("mol_drum."):
        return _documented(objects, target)
    kinds = _KINDS.get(role)
    found = [n for n, o in objects.items() if (n == target or n.endswith("." + target))
             and (kinds is None or o.objtype in kinds)]
    for scope in (f"{module}.{cls}" if module and cls else None, module):
        near = [n for n in found if scope and n.startswith(scope + ".")]
        if len(near) == 1:
            return near[0]
    door = _documented(objects, f"mol_drum.{target}") if _object(f"mol_drum.{target}") \
        is not None else None
    if door is not None:
        return door
    if len(found) == 1:
        return found[0]
    for scope in (f"{module}.{cls}" if module and cls else None, module):
        home = _documented(objects, f"{scope}.{target}") if scope else None
        if home is not None:
            return home
    held = {id(getattr(m, target)): n for n, o in objects.items() if o.objtype == "module"
            and hasattr(m := sys.modules.get(n), target) and "." not in target}
    if len(held) == 1:              # one constant of that name in the package
        return _documented(objects, next(iter(held.values())) + "." + target)
    return None


def _resolve(app, env, node, contnode):
    """A mol_drum reference that Sphinx did not find, resolved at its home (:func:`_home`)."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    home = _home(env, target, node.get("reftype"), node.get("py:module"),
                 node.get("py:class"))
    if home is None or home == target:
        return None
    found = env.get_domain("py").resolve_any_xref(env, node["refdoc"], app.builder, home,
                                                  node, contnode)
    return found[0][1] if found else None


def setup(app):
    app.connect("missing-reference", _resolve)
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
