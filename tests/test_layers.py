"""The package's import graph runs one way: model -> numerics -> run -> io -> analysis ->
batch -> inverse -> verification (docs/architecture.md). Every import inside mol_drum, at
module level or inside a function, is read from the source with ``ast``; an edge from a
lower layer to a higher one fails, except the short list of convenience methods below that
reach up on purpose (lazily, inside the method)."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "mol_drum"

#: Layers, lowest first. ``_checks`` (number validation) and ``_lazy`` (the lazy public
#: names of every package's front page) are shared helpers below everything.
LAYERS = ["_checks", "_lazy", "model", "numerics", "run", "io", "analysis", "batch", "inverse",
          "verification"]
#: The entry points and the package's front door may import anything.
TOP = {"__init__", "__main__", "validate", "bench", "plot"}

#: (importing module, imported module): the convenience methods allowed to reach up.
ALLOWED_UPWARD = {
    ("mol_drum.model.scene", "mol_drum.io.scenefile"),     # Scene.from_toml / to_toml
    ("mol_drum.run.result", "mol_drum.io.export"),         # Result.save / to_csv
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, name: str | None = None):
    """(lineno, absolute module) for every import of a mol_drum module in ``path``."""
    name = name or _module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("mol_drum"):
                continue
            if node.module is None or target in ("mol_drum",):
                # "from . import x": each name may be a module
                for alias in node.names:
                    yield node.lineno, f"{target}.{alias.name}"
            else:
                yield node.lineno, target
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("mol_drum"):
                    yield node.lineno, alias.name


def _layer(module: str):
    parts = module.split(".")
    if parts[0] != "mol_drum":
        return None
    head = parts[1] if len(parts) > 1 else "__init__"
    if head in LAYERS:
        return LAYERS.index(head)
    return "top"     # an entry module, or a name taken from the package's front door


def _edges():
    for path in sorted(PACKAGE.rglob("*.py")):
        src = _module_name(path)
        for lineno, dst in _imports(path):
            yield path, lineno, src, dst


def test_every_module_belongs_to_a_layer():
    stray = [str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
             if _layer(_module_name(p)) == "top"
             and _module_name(p).split(".")[-1] not in TOP | {"mol_drum"}]
    assert not stray, f"modules outside the layers {LAYERS}: {stray}"


def _violations(edges):
    bad = []
    for path, lineno, src, dst in edges:
        ls, ld = _layer(src), _layer(dst)
        if ls == "top" or ls is None:
            continue
        if ld == "top" and dst != "mol_drum.__version__":
            bad.append(f"{path}:{lineno} {src} -> {dst} (entry module)")
        elif isinstance(ld, int) and ld > ls and (src, dst) not in ALLOWED_UPWARD:
            bad.append(f"{path}:{lineno} {src} -> {dst}")
    return bad


def test_imports_run_one_way():
    bad = _violations(_edges())
    assert not bad, "imports that run upward:\n" + "\n".join(bad)


def test_the_allowed_upward_edges_exist_and_are_lazy():
    """The exception list stays short and true: each edge exists, inside a function."""
    found = {}
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        top_level = {id(n) for n in tree.body}
        src = _module_name(path)
        for lineno, dst in _imports(path):
            if (src, dst) in ALLOWED_UPWARD:
                node = next(n for n in ast.walk(tree)
                            if isinstance(n, ast.ImportFrom) and n.lineno == lineno)
                found[(src, dst)] = id(node) not in top_level
    assert set(found) == ALLOWED_UPWARD
    assert all(found.values()), found


@pytest.mark.parametrize("src, stmt", [("mol_drum.model.params", "from ..run.solve import solve"),
                                       ("mol_drum.numerics.grid", "from ..io import plot"),
                                       ("mol_drum.run.solve", "from .. import Scene"),
                                       ("mol_drum.io.cli", "import mol_drum.verification")])
def test_the_guard_catches_an_upward_edge(src, stmt, tmp_path):
    """The rule is not vacuous: a planted upward import, read like the real ones, fails."""
    planted = tmp_path / "planted.py"
    planted.write_text(f"def f():\n    {stmt}\n")
    edges = [(planted, lineno, src, dst) for lineno, dst in _imports(planted, src)]
    assert len(edges) == 1 and _violations(edges)


def _private_names(path: Path, name: str | None = None):
    """(lineno, module, name) for every ``from mol_drum.x import _name`` in ``path`` (a
    private module-level name; dunders are not private)."""
    name = name or _module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if not isinstance(node, ast.ImportFrom) or node.module is None:
            continue
        base = package[: len(package) - node.level + 1] if node.level else []
        target = ".".join(base + [node.module])
        if target.startswith("mol_drum"):
            for alias in node.names:
                if alias.name.startswith("_") and not alias.name.startswith("__"):
                    yield node.lineno, target, alias.name


def _private_violations(found):
    """The private names taken across layers (a layer's own helpers stay inside it)."""
    return [f"{path}:{lineno} {src} imports {dst}.{name}"
            for path, src, (lineno, dst, name) in found if _layer(src) != _layer(dst)]


def test_no_private_name_is_imported_across_layers():
    """A layer's ``_name`` is its own: another layer uses only public names (the fourth
    architecture review: ``model.params._DictRoundTrip`` in numerics, now ``DictRoundTrip``)."""
    found = [(path, _module_name(path), hit) for path in sorted(PACKAGE.rglob("*.py"))
             for hit in _private_names(path)]
    bad = _private_violations(found)
    assert not bad, "private names imported across layers:\n" + "\n".join(bad)


@pytest.mark.parametrize("src, stmt, refused", [
    ("mol_drum.numerics.grid", "from ..model.params import _DictRoundTrip", True),
    ("mol_drum.numerics.grid", "from mol_drum.model.params import _DictRoundTrip", True),
    ("mol_drum.analysis.frames", "from .diagram import _calibration", False),     # one layer
    ("mol_drum.numerics.grid", "from ..model.params import DictRoundTrip as _D", False),
])
def test_the_guard_catches_a_private_import(src, stmt, refused, tmp_path):
    planted = tmp_path / "planted.py"
    planted.write_text(f"def f():\n    {stmt}\n")
    found = [(planted, src, hit) for hit in _private_names(planted, src)]
    assert bool(_private_violations(found)) is refused
