"""The documentation is true: README.md and docs/*.md, block by block and name by name.

- Every fenced code block is its own test, named after its page and line
  (``test_python_block[README.md:24]``). ``python`` blocks run; the blocks of one page share one
  namespace in page order, as a reader types them (a block's test first runs the blocks
  above it that have not run yet). ``sh`` blocks: every ``python -m mol_drum...`` command
  is parsed by that module's own command line (nothing runs), every ``python path.py``
  names a file that exists and every ``pip install ".[extra]"`` an extra of pyproject.toml.
  A block that is not meant to run is preceded by ``<!-- no-test -->``; a block that takes
  more than a few seconds by ``<!-- slow -->`` (it gets the ``slow`` marker). Blocks
  without a language (diagrams, listings) are text.
- Every ``mol_drum.x.y`` named on a page imports (a module, or an attribute of one).
- Every relative link and image exists, and so does every backticked path into the
  repository (one that starts with a top-level folder, or names a ``.md`` file).
"""

from __future__ import annotations

import argparse
import contextlib
import doctest
import importlib
import io
import re
import shlex
import textwrap
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import mol_drum
from mol_drum import Scene
from mol_drum.numerics.grid import DEFAULT_GRID

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = {"sh", "bash", "shell", "console"}
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<info>[^\n`]*)\n(?P<body>.*?)^(?P=indent)```[ \t]*$",
                   re.M | re.S)


@dataclass(frozen=True)
class Block:
    page: Path
    line: int               # of the opening fence, 1-based
    lang: str
    code: str
    marks: frozenset        # from the comment line above the fence: "no-test", "slow"

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks_of(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    found = []
    for m in FENCE.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        above = [ln.strip() for ln in text[:m.start()].splitlines() if ln.strip()]
        marks = set(re.findall(r"<!--\s*([\w-]+)\s*-->", above[-1])) if above else set()
        lang = m["info"].strip().split()[0] if m["info"].strip() else ""
        code = textwrap.dedent("\n".join(ln[len(m["indent"]):] for ln in
                                         m["body"].splitlines()))
        found.append(Block(page, line, lang, code, frozenset(marks)))
    return found


def prose_of(page: Path) -> str:
    """The page without its fenced blocks (blank lines instead, so line numbers hold)."""
    return FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), page.read_text(encoding="utf-8"))


BLOCKS = [b for page in PAGES for b in blocks_of(page) if b.lang == "python" or b.lang in SHELL]
PYTHON = [b for b in BLOCKS if b.lang == "python"]


def _param(block: Block):
    marks = [pytest.mark.slow] if "slow" in block.marks else []
    if "no-test" in block.marks:
        marks.append(pytest.mark.skip(reason="marked <!-- no-test --> on the page"))
    return pytest.param(block, id=block.id, marks=marks)


# ---------------------------------------------------------------------------- python blocks

@dataclass
class _PageRun:
    """The namespace of one page's python blocks, run in page order, and their output."""
    folder: Path
    namespace: dict = field(default_factory=lambda: {"__name__": "__main__"})
    done: set = field(default_factory=set)
    output: dict = field(default_factory=dict)


_RUNS: dict[Path, _PageRun] = {}


@pytest.fixture
def run_python(tmp_path_factory, monkeypatch, paper_default_run):
    """``run_python(block)``: run the page's python blocks up to ``block`` in its namespace,
    in a scratch folder of the page; returns the block's printed output.

    ``solve(Scene.paper())`` on the default grid is the session's shared run
    (:func:`conftest.paper_default_run`): the same call, made once.
    """
    real_solve = mol_drum.solve

    def solve(scene=None, grid=None, **options):
        if (scene is None or scene == Scene.paper()) and grid in (None, DEFAULT_GRID) \
                and not options:
            return paper_default_run
        return real_solve(scene, grid, **options)

    monkeypatch.setattr(mol_drum, "solve", solve)

    def run(block: Block) -> str:
        state = _RUNS.setdefault(block.page, _PageRun(tmp_path_factory.mktemp("doc")))
        monkeypatch.chdir(state.folder)
        for earlier in blocks_of(block.page):
            if earlier.lang != "python" or earlier.line in state.done:
                continue
            if earlier.line < block.line and "no-test" in earlier.marks:
                continue
            buffer = io.StringIO()
            try:
                with contextlib.redirect_stdout(buffer):
                    exec(compile(earlier.code, earlier.id, "exec"), state.namespace)  # noqa: S102
            except Exception:
                if earlier.line != block.line:
                    pytest.fail(f"the block above, {earlier.id}, fails")
                raise
            state.done.add(earlier.line)
            state.output[earlier.line] = buffer.getvalue()
            if earlier.line == block.line:
                break
        return state.output[block.line]

    return run


# ----------------------------------------------------------------------------- shell blocks

class _Parsed(BaseException):
    """Raised where a command line would start its work: the arguments were accepted."""


def _commands(code: str):
    """Each command of a shell block, as argv lists (continuations joined, comments cut)."""
    for line in code.replace("\\\n", " ").splitlines():
        argv = shlex.split(line, comments=True)
        command = []
        for token in argv + [";"]:
            if token in {"&&", "||", ";", "|"}:
                while command and re.fullmatch(r"[A-Z_][A-Z0-9_]*=\S*", command[0]):
                    command.pop(0)                       # VAR=value prefixes
                if command:
                    yield command
                command = []
            else:
                command.append(token)


def _check_command(argv: list[str], monkeypatch) -> None:
    if argv[0] == "mol_drum":
        argv = ["python", "-m", "mol_drum", *argv[1:]]
    if argv[0] not in {"python", "python3"} or len(argv) < 2:
        if argv[0] == "pip":
            _check_extras(argv)
        return
    if argv[1].endswith(".py"):
        assert (ROOT / argv[1]).is_file(), f"{argv[1]} does not exist"
        return
    if argv[1] != "-m" or not argv[2].split(".")[0] == "mol_drum":
        return
    module = "mol_drum.__main__" if argv[2] == "mol_drum" else argv[2]
    main = getattr(importlib.import_module(module), "main", None)
    assert callable(main), f"{argv[2]} has no command line (main)"
    real = argparse.ArgumentParser.parse_known_args
    depth = [0]

    def parse_only(self, args=None, namespace=None):
        depth[0] += 1
        try:
            known, extras = real(self, args, namespace)
        finally:
            depth[0] -= 1
        if depth[0]:
            return known, extras
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_known_args", parse_only)
    try:
        main(argv[3:])
    except _Parsed:
        return
    except SystemExit as exc:
        assert exc.code in (0, None), f"{shlex.join(argv)}: refused by its parser"
        return
    finally:
        monkeypatch.undo()
    pytest.fail(f"{shlex.join(argv)} returned without parsing its arguments")


def _check_extras(argv):
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    for token in argv:
        for name in re.findall(r"\[([\w,-]+)\]", token):
            for extra in name.split(","):
                assert extra in extras, f"pip install {token}: no extra {extra!r}"


# -------------------------------------------------------------------------------- the tests

def test_every_page_has_blocks_and_the_ids_are_unique():
    assert len(BLOCKS) >= 10
    assert len({b.id for b in BLOCKS}) == len(BLOCKS)


@pytest.mark.parametrize("block", [_param(b) for b in PYTHON])
def test_python_block(block, run_python):
    """The block runs to its end in its page's namespace (after the blocks above it)."""
    run_python(block)
    assert block.line in _RUNS[block.page].done, f"{block.id} did not run"


@pytest.mark.parametrize("block", [_param(b) for b in BLOCKS if b.lang in SHELL])
def test_shell_block(block, monkeypatch):
    commands = list(_commands(block.code))
    assert commands, "a shell block without a command"
    for argv in commands:
        _check_command(argv, monkeypatch)


def test_readme_example_is_a_conserving_result(run_python):
    """The front page's example: ``result`` is a Result that conserves the tracer."""
    blocks = [b for b in blocks_of(ROOT / "README.md") if b.lang == "python"]
    run_python(blocks[-1])
    result = _RUNS[blocks[0].page].namespace["result"]
    assert isinstance(result, mol_drum.Result)
    assert result.mass_drift <= 1e-10


@pytest.mark.slow
def test_comparing_page_says_what_its_code_prints(run_python):
    """docs/comparing.md: the synthetic camera's gain 0.8 and offset 0.1 come back from the
    calibration; the differing parameter and the figures are the ones the page names."""
    blocks = [b for b in blocks_of(ROOT / "docs" / "comparing.md") if b.lang == "python"]
    out = "".join(run_python(b) for b in blocks)
    gain, offset = (float(v) for v in re.search(r"gain ([\d.]+), offset ([\d.]+)",
                                                 out).groups())
    assert gain == pytest.approx(0.8, abs=0.08) and offset == pytest.approx(0.1, abs=0.03)
    assert "diffusion.surface_axial: 30 -> 45" in out
    namespace = _RUNS[blocks[0].page].namespace
    assert set(namespace["figures"]) == {"compare_diagram.png", "compare_cross_section.png"}


def _names():
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for name in sorted(set(re.findall(r"\bmol_drum(?:\.[A-Za-z_]\w*)+", text))):
            yield pytest.param(name, id=f"{page.relative_to(ROOT)}:{name}")


def resolve(name: str):
    """The object a dotted name denotes: its longest importable module, then attributes."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError as exc:
            if exc.name not in {".".join(parts[:j]) for j in range(1, i + 1)}:
                raise                     # the module exists but an import inside it fails
            continue
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


@pytest.mark.parametrize("name", list(_names()))
def test_named_module_imports(name):
    """A ``mol_drum.x.y`` named on a page imports, and denotes a module, class, function or
    value of the package (not a name that merely resolves to ``None``)."""
    try:
        obj = resolve(name)
    except (ImportError, AttributeError) as exc:
        pytest.fail(f"{name} does not import: {exc}")
    assert obj is not None, f"{name} is None"


def _targets():
    tops = {p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith("_")}
    for page in PAGES:
        for n, line in enumerate(prose_of(page).splitlines(), 1):
            where = f"{page.relative_to(ROOT)}:{n}"
            for target in re.findall(r"\]\(([^)\s]+)\)", line):
                if not re.match(r"[a-z]+:|#", target):
                    yield pytest.param(page.parent / target.split("#")[0],
                                       id=f"{where}:{target}")
            for path in re.findall(r"`([\w./-]+/[\w.-]+|[\w.-]+\.md)`", line):
                if path.endswith(".md") and not (page.parent / path).exists():
                    yield pytest.param(ROOT / path, id=f"{where}:{path}")
                elif path.split("/")[0] in tops and not path.startswith("docs/_build"):
                    yield pytest.param(ROOT / path, id=f"{where}:{path}")


@pytest.mark.parametrize("target", list(_targets()))
def test_linked_file_exists(target):
    assert target.exists(), f"{target.relative_to(ROOT)} does not exist"


def test_package_docstring_example():
    failures, tried = doctest.testmod(mol_drum, verbose=False)[:2]
    assert tried > 0 and failures == 0
