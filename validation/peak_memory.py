"""The peak RSS of one ``python -m mol_drum COMMAND ...`` child against the memory estimate
it prints, for validation/memory_run_peak.py and validation/memory_analyse_peak.py.

The child runs under a small wrapper process that ran nothing else, so
``resource.getrusage(RUSAGE_CHILDREN)`` of the wrapper is that child's peak alone.
"""

import re
import subprocess
import sys

WRAPPER = """
import resource, subprocess, sys
p = subprocess.run(sys.argv[1:], capture_output=True, text=True)
sys.stdout.write(p.stdout); sys.stderr.write(p.stderr)
print("PEAK", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024)
sys.exit(p.returncode)
"""

#: The estimate's line in a command's output: ``memory    estimated [about] 12.3 MiB``.
ESTIMATE = re.compile(r"memory\s+estimated (?:about )?([\d.]+) (MiB|GiB)")


def peak_and_estimate(name, args, root):
    """(peak, estimate) in bytes of ``python -m mol_drum *args`` run from ``root``;
    SystemExit naming ``name`` when the command fails."""
    cmd = [sys.executable, "-c", WRAPPER, sys.executable, "-m", "mol_drum", *args]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=root,
                       env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})
    if p.returncode:
        raise SystemExit(f"{name}: {p.stderr.strip()}")
    peak = int(re.search(r"PEAK (\d+)", p.stdout).group(1))
    value, unit = ESTIMATE.search(p.stdout).groups()
    return peak, float(value) * (2**30 if unit == "GiB" else 2**20)
