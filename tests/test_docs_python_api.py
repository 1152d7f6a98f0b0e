"""docs/python_api.md's worked example runs as written, and prints what the page says it prints (the planner, the
plan's figures and positions, the MERNN's tracking loop, used as a library)."""
from __future__ import annotations

import re
import subprocess
import sys

from conftest import REPO


def test_the_python_api_example_runs_as_written():
    page = (REPO / "docs" / "python_api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    assert len(blocks) == 1
    proc = subprocess.run([sys.executable, "-c", blocks[0]], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    figures = re.search(r"makespan ([\d.]+) s, sum of costs ([\d.]+) s, planned in [\d.]+ s", out)
    assert figures, out
    arrivals = [float(a) for a in re.findall(r"arrives at ([\d.]+) s", out)]
    assert len(arrivals) == 2 and float(figures[1]) == max(arrivals), out
    closest = re.search(r"closest approach ([\d.]+) m .*= ([\d.]+) m\)", out)
    assert closest and float(closest[1]) >= float(closest[2]), out
    tracked = re.search(r"largest position error ([\d.]+) cm", out)
    assert tracked and float(tracked[1]) < 0.5, out
