"""Guard rails of the house (issue 24 item 5; the fourth architecture review, F10, F11, F13):
no function over 80 lines of code, no hand-written range or choice message outside
``_checks``, no function that shadows its own module, and docs/architecture.md names every
module. Each rule is read from the source with ``ast`` and has a planted case that it must
refuse, so that it cannot pass vacuously.

The allowed sets below are open items of other branches: each names its item, and shrinks
when that item is merged.
"""

import ast
import importlib
import re
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "mol_drum"
MODULES = sorted(PACKAGE.rglob("*.py"))

# -- no function over 80 lines of code -------------------------------------------------------

MAX_LINES = 80
#: Functions allowed over MAX_LINES, until the item named beside each is merged.
LONG_ALLOWED: set = set()


def _docstring_lines(node) -> int:
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        return body[0].end_lineno - body[0].lineno + 1
    return 0


def _long_functions(tree, rel: str):
    """``rel:name`` (nested: ``outer.inner``) and length of each function whose lines from
    ``def`` to its end, without the docstring, exceed MAX_LINES."""
    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                n = child.end_lineno - child.lineno + 1 - _docstring_lines(child)
                if n > MAX_LINES:
                    yield f"{rel}:{name}", n
                yield from visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                yield from visit(child, f"{prefix}{child.name}.")
    yield from visit(tree, "")


def test_no_function_is_over_80_lines_of_code():
    found = {name: n for path in MODULES for name, n in _long_functions(
        ast.parse(path.read_text()), str(path.relative_to(PACKAGE)))}
    bad = {k: v for k, v in found.items() if k not in LONG_ALLOWED}
    assert not bad, f"functions over {MAX_LINES} lines of code (docstring excluded): {bad}"
    assert LONG_ALLOWED <= set(found), f"shrink LONG_ALLOWED: {LONG_ALLOWED - set(found)}"


def test_the_length_rule_refuses_a_long_function():
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    short = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES - 1))
    doc = '    """' + "\n" * 30 + '    """\n'
    assert [n for _, n in _long_functions(ast.parse(f"def f():\n{body}\n"), "m")] == [81]
    assert not list(_long_functions(ast.parse(f"def f():\n{doc}{short}\n"), "m"))
    nested = f"class A:\n    def g(self):\n    {body.replace(chr(10), chr(10) + '    ')}\n"
    assert [k for k, _ in _long_functions(ast.parse(nested), "m")] == ["m:A.g"]


# -- range and choice messages live in _checks ------------------------------------------------

PHRASES = ("must be one of", "is out of range")
#: Modules allowed to write these phrases, and why.
MESSAGES_ALLOWED = {
    "_checks.py",                           # their home
    "model/params.py",                      # the metadata validator: a ParameterError with .key
    "model/paths.py",                       # an index of a parameter path, not a value
}


def _messages(tree):
    """(lineno, text) of each string in a ``raise`` that holds one of PHRASES (the text of
    an f-string's literal parts)."""
    for node in ast.walk(tree):
        if not isinstance(node, ast.Raise) or node.exc is None:
            continue
        for sub in ast.walk(node.exc):
            if isinstance(sub, ast.Constant) and isinstance(sub.value, str) \
                    and any(p in sub.value for p in PHRASES):
                yield sub.lineno, sub.value


def test_range_and_choice_messages_come_from_checks():
    """F10: "must be one of"/"is out of range" written by hand outside ``_checks``; use
    ``require_number``/``require_choice``/``require_flag`` (the same value is then accepted
    or refused everywhere: ``fps=True`` was a movie's frame rate)."""
    found = {}
    for path in MODULES:
        rel = str(path.relative_to(PACKAGE))
        for lineno, _ in _messages(ast.parse(path.read_text())):
            found.setdefault(rel, []).append(lineno)
    bad = {k: v for k, v in found.items() if k not in MESSAGES_ALLOWED}
    assert not bad, f"hand-written range or choice messages (use mol_drum._checks): {bad}"
    assert MESSAGES_ALLOWED <= set(found), f"shrink MESSAGES_ALLOWED: " \
                                           f"{MESSAGES_ALLOWED - set(found)}"


def test_the_message_rule_refuses_a_hand_written_message():
    planted = ('def f(fps):\n    if fps <= 0:\n'
               '        raise ValueError(f"fps = {fps!r} is out of range: need > 0")\n'
               '    """A docstring may say a value is out of range."""\n')
    assert [n for n, _ in _messages(ast.parse(planted))] == [3]


# -- no function shadows its own module --------------------------------------------------------

#: Packages whose attribute of a submodule's name is not that module, and why: none.
#: (inverse/fit.py became fitting.py and batch/sweep.py sweeping.py; their former dotted
#: names are deprecated aliases in sys.modules, ``mol_drum._lazy.moved_module``, with no
#: file, so that this rule does not see them.)
SHADOW_ALLOWED: set[str] = set()
# (mol_drum.analysis.compare is the module: analysis/__init__.py lets the module win.)


def _module_names():
    for path in MODULES:
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] in ("__init__", "__main__"):
            continue
        yield ".".join(parts)


def _shadowed(package, name, module):
    """The package's attribute ``name`` is something other than its submodule ``module``."""
    value = getattr(package, name, module)
    return value is not module


def _check_not_shadowed(name):
    module = importlib.import_module(name)
    parent, _, leaf = name.rpartition(".")
    shadowed = _shadowed(sys.modules[parent], leaf, module)
    assert shadowed is (name in SHADOW_ALLOWED), (
        f"{parent}.{leaf} is not the module {name}" if shadowed
        else f"{name} is no longer shadowed: drop it from SHADOW_ALLOWED")


@pytest.mark.parametrize("name", sorted(_module_names()))
def test_no_function_shadows_its_module(name):
    """F11: ``import mol_drum.inverse.fit as m`` bound the function ``fit``, because the
    package imported it over its module."""
    _check_not_shadowed(name)


def test_the_shadow_rule_fails_on_a_reintroduced_shadow(monkeypatch):
    """The package's function over its module again (as ``from .fitting import fitting``
    would do): the rule refuses it."""
    import mol_drum.inverse

    monkeypatch.setattr(mol_drum.inverse, "fitting", mol_drum.inverse.fit)
    with pytest.raises(AssertionError, match="is not the module mol_drum.inverse.fitting"):
        _check_not_shadowed("mol_drum.inverse.fitting")


@pytest.mark.parametrize("old, new, name", [
    ("mol_drum.inverse.fit", "mol_drum.inverse.fitting", "DEFAULT_FREE"),
    ("mol_drum.inverse.fit", "mol_drum.inverse.fitting", "fit"),
    ("mol_drum.batch.sweep", "mol_drum.batch.sweeping", "run_plan"),
])
def test_a_renamed_module_is_importable_by_its_former_name_with_a_warning(old, new, name):
    namespace = {}
    with pytest.warns(DeprecationWarning, match=f"{old} is now {new}"):
        exec(f"from {old} import {name}", namespace)
    assert namespace[name] is getattr(importlib.import_module(new), name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        alias = importlib.import_module(old)        # no warning until a name is taken
        assert not hasattr(alias, "__file__")       # a probe of the alias: quiet, absent
        parent, _, leaf = old.rpartition(".")
        assert getattr(sys.modules[parent], leaf) is getattr(importlib.import_module(new),
                                                             leaf)   # the function
    with pytest.raises(ImportError), pytest.warns(DeprecationWarning):
        exec(f"from {old} import no_such_name", {})


def test_the_shadow_rule_sees_a_shadow():
    import types

    package, module = types.ModuleType("p"), types.ModuleType("p.f")
    package.f = lambda: None
    assert _shadowed(package, "f", module)
    package.f = module
    assert not _shadowed(package, "f", module)


# -- the fit's entry points take component values, not flat keywords --------------------------

#: At most this many parameters (``**deprecated``, the former flat keywords, not counted).
MAX_PARAMETERS = 14


def _parameters(fn) -> list[str]:
    import inspect

    return [p.name for p in inspect.signature(fn).parameters.values()
            if p.kind is not p.VAR_KEYWORD]


@pytest.mark.parametrize("name", ["fit", "fit_study"])
def test_the_fit_s_entry_points_have_at_most_14_parameters(name):
    """Issue 24: fit had 25 flat keywords, then 16; free, tie, bounds and steps are one
    ``Free`` now, as solver, polish and limits are one value each."""
    import mol_drum.inverse

    got = _parameters(getattr(mol_drum.inverse, name))
    assert len(got) <= MAX_PARAMETERS, f"{name} has {len(got)} parameters: {got}"


def test_the_parameter_count_sees_a_long_signature():
    def long(a, b, *, c, d, e, f, g, h, i, j, k, m, n, o, p, **deprecated):
        pass
    assert len(_parameters(long)) == 15 > MAX_PARAMETERS


# -- docs/architecture.md names every module ---------------------------------------------------

PAGE = ROOT / "docs" / "architecture.md"
_ROW = re.compile(r"^\| (`[^|]*`) \|.*\| ([^|]*) \|$", re.M)


def _named(page: str) -> dict[str, set[str]]:
    """Layer folder (``model``, ..., ``_checks``) -> the names in its row's modules cell
    (``grid.py``, ``integrators/``, ...)."""
    rows = {}
    for first, modules in _ROW.findall(page):
        names = set(re.findall(r"`([\w./]+)`", modules))
        for layer in re.findall(r"`([\w]+)/?`", first):
            rows[layer] = names
    return rows


def _unnamed(page: str, files) -> list[str]:
    rows = _named(page)
    missing = []
    for rel in files:
        parts = rel.parts
        if parts[-1] == "__init__.py" and len(parts) == 2:
            continue                                # a layer's front page
        if len(parts) == 1:
            layer = rel.stem
            if layer in rows and rel.name in rows[layer]:
                continue
            if f"`{rel.name}`" in page or f"`mol_drum/{rel.name}`" in page:
                continue                            # the front door and the entry modules
            missing.append(str(rel))
            continue
        names = rows.get(parts[0], set())
        if len(parts) == 2 and parts[1] in names:
            continue
        if len(parts) > 2 and (f"{parts[1]}/" in names and (
                parts[-1] in names or parts[0] != "numerics")):
            continue                                # a sub-package: named as a folder
        missing.append(str(rel))
    return missing


def test_the_architecture_page_names_every_module():
    """F13: the page named 7 of analysis/'s 16 modules and 7 of inverse/'s 12."""
    missing = _unnamed(PAGE.read_text(), [p.relative_to(PACKAGE) for p in MODULES])
    assert not missing, f"modules docs/architecture.md does not name: {missing}"


def test_the_page_rule_sees_a_missing_module():
    page = PAGE.read_text()
    assert _unnamed(page, [Path("analysis/new_thing.py")]) == ["analysis/new_thing.py"]
    assert _unnamed(page.replace("`inner.py`, ", ""), [Path("analysis/inner.py")])
    assert not _unnamed(page, [Path("verification/bench/pareto.py")])
