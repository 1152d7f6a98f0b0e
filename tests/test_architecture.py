"""The algorithm cores know nothing of ROS or plotting: importing them loads neither rclpy nor matplotlib."""
from __future__ import annotations

import subprocess
import sys

import pytest

CORES = [
    "mrnav_sim.model.kinematics", "mrnav_sim.model.geometry", "mrnav_sim.model.scenario", "mrnav_sim.sim.fleet", "mrnav_sim.launch.metrics",
    "mrnav_sim.launch.run_log", "mrnav_sim.model.config_schema", "mrnav_sim.sim.sim_config", "mrnav_sim.inspect.topic_rate",
    "mrnav_sim.model.text_file", "mrnav_sim.record.bag_types", "mrnav_sim.record.bag_file", "mrnav_sim.launch.output_dir",
    "mrnav_planner.quarter_orbits", "mrnav_planner.pso", "mrnav_planner.tighten", "mrnav_planner.smoothing",
    "mrnav_planner.timing", "mrnav_planner.multirobot", "mrnav_planner.clearance", "mrnav_planner.planner",
    "mrnav_planner.config", "mrnav_planner.velocity_tuning", "mrnav_planner.coordination",
    "mrnav_controller.mernn", "mrnav_controller.features", "mrnav_controller.trainer", "mrnav_controller.dataset",
    "mrnav_controller.teacher", "mrnav_controller.baselines", "mrnav_controller.model_file",
    "mrnav_controller.session", "mrnav_controller.tracking", "mrnav_controller.controllers",
]


@pytest.mark.parametrize("module", CORES)
def test_core_module_imports_no_ros_and_no_plotting(module):
    code = (f"import sys, {module}\n"
            "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'matplotlib', 'nav_msgs', 'geometry_msgs', 'mrnav_msgs', 'std_msgs'))\n"
            "print(','.join(bad))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"{module} pulls in {out.stdout.strip()}"
