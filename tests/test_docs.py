"""The examples in the README and the package docstring run as written."""

import doctest
import re
from pathlib import Path

import mol_drum
from mol_drum import Scene
from mol_drum.numerics.grid import DEFAULT_GRID

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_readme_has_python_examples():
    assert len(_python_blocks()) >= 2


def test_readme_python_examples_run(paper_default_run, monkeypatch, tmp_path):
    """Each block runs as written and ends with a conserving Result named ``result``.

    ``solve(Scene.paper())`` on the default grid, the first example, is the session's shared
    run (:func:`conftest.paper_default_run`): the same call, made once.
    """
    real_solve = mol_drum.solve

    def solve(scene=None, grid=None, **options):
        if (scene is None or scene == Scene.paper()) and grid in (None, DEFAULT_GRID) \
                and not options:
            return paper_default_run
        return real_solve(scene, grid, **options)

    monkeypatch.setattr(mol_drum, "solve", solve)
    monkeypatch.chdir(tmp_path)                    # the examples write their files here
    for block in _python_blocks():
        namespace = {}
        exec(compile(block, str(README), "exec"), namespace)   # noqa: S102
        result = namespace["result"]
        assert isinstance(result, mol_drum.Result)
        assert result.mass_drift <= 1e-10


def test_package_docstring_example():
    failures, tried = doctest.testmod(mol_drum, verbose=False)[:2]
    assert tried > 0 and failures == 0
