"""The algorithm cores know nothing of ROS or plotting: importing them loads neither rclpy nor matplotlib."""
from __future__ import annotations

import importlib.util
from pathlib import Path
import subprocess
import sys

import pytest

# Subpackages that are algorithm cores as a whole: every module in them, present and future, is checked.
PURE_PACKAGES = [
    "mrnav_sim.model", "mrnav_planner.path", "mrnav_planner.fleet", "mrnav_planner.live",
    "mrnav_controller.network", "mrnav_controller.training", "mrnav_controller.control",
    "mrnav_controller.evaluation",
]
# Pure modules that live beside ROS adapters in their package.
PURE_MODULES = [
    "mrnav_sim.sim.fleet", "mrnav_sim.sim.disturbances", "mrnav_sim.sim.sim_config", "mrnav_sim.launch.metrics",
    "mrnav_sim.launch.run_log", "mrnav_sim.launch.output_dir", "mrnav_sim.inspect.topic_rate",
    "mrnav_sim.record.bag_types", "mrnav_sim.record.bag_file", "mrnav_sim.launch.task_list",
    "mrnav_sim.launch.mission_summary",
    "mrnav_planner.planner", "mrnav_planner.errors", "mrnav_planner.config", "mrnav_planner.report",
    "mrnav_planner.randmaps",
]


def _modules_of(package: str) -> list[str]:
    root = Path(importlib.util.find_spec(package).submodule_search_locations[0])
    return sorted(f"{package}.{p.stem}" for p in root.glob("*.py") if p.stem != "__init__")


CORES = sorted({m for pkg in PURE_PACKAGES for m in _modules_of(pkg)} | set(PURE_MODULES))


def test_the_pure_subpackages_are_found():
    assert len(CORES) >= 40, CORES
    assert "mrnav_planner.fleet.coordination" in CORES and "mrnav_controller.network.mernn" in CORES


@pytest.mark.parametrize("module", CORES)
def test_core_module_imports_no_ros_and_no_plotting(module):
    code = (f"import sys, {module}\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'matplotlib', 'nav_msgs', 'geometry_msgs', 'mrnav_msgs', 'std_msgs'))\n"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"{module} pulls in {out.stdout.strip()}"
