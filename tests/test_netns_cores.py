"""Two emulated hosts with CPUs of their own: how the CPUs are split, and that a command runs on its side's (no root)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from mrnav_sim.launch.netns import _ON_CORES, TwoHosts, core_split


def test_the_first_half_of_the_cpus_goes_to_a_and_the_rest_to_b():
    assert core_split([1, 0]) == {"a": [0], "b": [1]}
    assert core_split([0, 1, 2]) == {"a": [0], "b": [1, 2]}
    assert core_split([4, 6, 5, 7]) == {"a": [4, 5], "b": [6, 7]}
    assert core_split([3]) is None and core_split([]) is None
    mine = sorted(os.sched_getaffinity(0))
    split = core_split()
    assert split is None if len(mine) < 2 else split["a"] + split["b"] == mine


def test_a_command_runs_in_its_namespace_and_only_with_own_cores_on_its_cpus():
    shared = TwoHosts(tag=7)
    assert shared.command("b", ["true"]) == ["ip", "netns", "exec", shared.names["b"], "true"]
    own = TwoHosts(tag=7, own_cores=True)
    own.cores = {"a": [0], "b": [1]}
    cmd = own.command("b", ["true"])
    assert cmd[:4] == ["ip", "netns", "exec", own.names["b"]] and cmd[-1] == "true" and cmd[-2] == "1"


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs to tell a pinned child from its parent")
def test_the_pinning_prefix_sets_the_affinity_of_the_command_and_its_children():
    cpu = max(os.sched_getaffinity(0))
    child = "import os, subprocess, sys; print(sorted(os.sched_getaffinity(0)), subprocess.run([sys.executable, " \
            "'-c', 'import os; print(sorted(os.sched_getaffinity(0)))'], capture_output=True, text=True).stdout.strip())"
    out = subprocess.run([sys.executable, "-c", _ON_CORES, str(cpu), sys.executable, "-c", child],
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == [f"[{cpu}]", f"[{cpu}]"]
