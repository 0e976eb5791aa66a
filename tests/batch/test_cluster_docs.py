"""The cluster examples of docs/performance.md are valid as written (checked, not run)."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "performance.md"


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), re.DOTALL)


def test_python_examples_compile():
    blocks = _blocks("python")
    assert any("SLURMCluster" in b for b in blocks)
    for block in blocks:
        compile(block, str(DOC), "exec")


@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_batch_scripts_parse(tmp_path):
    scripts = _blocks("sh")
    assert any("#SBATCH" in s for s in scripts)
    for k, script in enumerate(scripts):
        path = tmp_path / f"block{k}.sh"
        path.write_text(script)
        r = subprocess.run(["bash", "-n", str(path)], capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr
