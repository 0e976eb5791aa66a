"""The examples in the README and the package docstring run as written."""

import doctest
import re
from pathlib import Path

import mol_drum

README = Path(__file__).resolve().parents[1] / "README.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


def test_readme_has_python_examples():
    assert len(_python_blocks()) >= 2


def test_readme_python_examples_run():
    """Each block runs as written and ends with a conserving Result named ``result``."""
    for block in _python_blocks():
        namespace = {}
        exec(compile(block, str(README), "exec"), namespace)   # noqa: S102
        result = namespace["result"]
        assert isinstance(result, mol_drum.Result)
        assert result.mass_drift <= 1e-10


def test_package_docstring_example():
    failures, tried = doctest.testmod(mol_drum, verbose=False)[:2]
    assert tried > 0 and failures == 0
