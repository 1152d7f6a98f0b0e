"""Tracking and mission metrics under disturbances: true-pose and estimate errors, the largest drift (pure)."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mrnav_controller.control.controllers import KanayamaController
from mrnav_controller.evaluation.reference_csv import write_reference
from mrnav_controller.evaluation.track import main as track_main
from mrnav_controller.evaluation.tracking import metrics, simulate
from mrnav_sim.sim.disturbances import Disturbances, OdomDrift
from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.launch.metrics import mission_metrics
from mrnav_sim.launch.run_log import RobotLog
from mrnav_sim.model.scenario import parse_scenario

T = 0.1
P = RobotParams()
EXTRA = {"max_position_error_m", "estimate_max_abs_error_x_m", "estimate_max_abs_error_y_m",
         "estimate_max_abs_error_yaw_rad", "max_odom_drift_m", "max_odom_drift_yaw_rad", "disturbances"}


def arc(n=151):
    k = np.arange(n)
    return np.column_stack([0.02 * k, 0.3 * np.sin(0.02 * k)])


def test_drifting_odometry_moves_the_true_pose_off_the_reference():
    drift = Disturbances(seed=1, odom_drift=OdomDrift(0.05, 0.0))
    run = simulate(arc(), T, P, KanayamaController(P), disturbances=drift)
    m = metrics(run)
    # The controller tracks what it sees: the estimate stays near the reference, the true pose goes with the drift.
    seen = max(m["estimate_max_abs_error_x_m"], m["estimate_max_abs_error_y_m"])
    assert m["max_odom_drift_m"] > 0.1
    assert m["max_position_error_m"] > 2 * seen
    assert m["max_position_error_m"] > 0.7 * m["max_odom_drift_m"]
    np.testing.assert_allclose(run.estimates[:, 2], run.poses[:, 2])  # no yaw drift configured
    clean = metrics(simulate(arc(), T, P, KanayamaController(P)))
    assert "max_odom_drift_m" not in clean  # the ideal protocol's result is unchanged


def test_lag_and_latency_cost_tracking_accuracy():
    ideal = metrics(simulate(arc(), T, P, KanayamaController(P), disturbances=Disturbances()))
    late = metrics(simulate(arc(), T, P, KanayamaController(P),
                            disturbances=Disturbances(actuator_time_constant_s=0.2, command_latency_steps=2)))
    assert ideal["max_odom_drift_m"] == 0.0
    assert late["max_position_error_m"] > 5 * ideal["max_position_error_m"]


def test_track_command_takes_a_disturbance_file(tmp_path):
    ref = tmp_path / "ref.csv"
    write_reference(ref, arc(), T)
    section = tmp_path / "d.yaml"
    section.write_text(yaml.safe_dump({"disturbances": {"seed": 1, "wheel_noise": 0.05,
                                                        "odom_drift": {"position_m_per_sqrt_s": 0.01}}}))
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(ref), "--out", str(out), "--controller", "kanayama",
                       "--disturbances", str(section)]) == 0
    result = json.loads(out.read_text())
    assert EXTRA <= set(result)
    assert result["disturbances"]["wheel_noise"] == 0.05 and result["max_odom_drift_m"] > 0


@pytest.mark.parametrize("content, message", [("disturbances: {wheel_noise: 3}", "wheel_noise"),
                                              ("disturbances: [1, 2", "malformed YAML"),
                                              (None, "file not found")])
def test_track_command_refuses_a_bad_disturbance_file(tmp_path, capsys, content, message):
    ref = tmp_path / "ref.csv"
    write_reference(ref, arc(), T)
    section = tmp_path / "d.yaml"
    if content is not None:
        section.write_text(content)
    assert track_main(["--reference", str(ref), "--out", str(tmp_path / "r.json"),
                       "--disturbances", str(section)]) == 2
    assert message in capsys.readouterr().err


def test_mission_metrics_report_estimate_errors_and_largest_drift():
    sc = parse_scenario({"name": "m", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 5.0, "ymax": 5.0},
                         "robots": [{"name": "a", "start": [1.0, 1.0], "goal": [1.3, 1.0]}],
                         "disturbances": {"odom_noise": {"position_m": 0.01}}})
    steps = range(4)
    true = {k: (1.0 + 0.1 * k, 1.0, 0.0) for k in steps}
    odom = {k: (1.0 + 0.1 * k + 0.01 * k, 1.0 - 0.02 * (k == 2), 0.03 * (k == 3)) for k in steps}
    ref = (np.arange(4) * T, np.array([[1.0 + 0.1 * k, 1.0, 0.0] for k in steps]))
    log = RobotLog.from_steps("a", T, true, {k: (0.1, 0.1) for k in steps}, ref, odom)
    m = mission_metrics(sc, [log], {"a": True}, {}, {}, 0.3, 0.1)
    r = m["robots"][0]
    assert r["max_abs_error_x_m"] == pytest.approx(0.0, abs=1e-12)  # the robot itself is on its reference
    assert r["estimate_max_abs_error_x_m"] == pytest.approx(0.03)
    assert r["estimate_max_abs_error_y_m"] == pytest.approx(0.02)
    assert r["estimate_max_abs_error_yaw_rad"] == pytest.approx(0.03)
    assert r["max_odom_drift_m"] == pytest.approx(np.hypot(0.03, 0.0))
    assert r["max_odom_drift_yaw_rad"] == pytest.approx(0.03)
    assert m["disturbances"]["odom_noise"] == {"position_m": 0.01, "yaw_rad": 0.0}
