"""Whole-graph runs of the launcher on small one-robot scenarios: every way a mission ends, and the MERNN
shown to drive (a start offset only a feedback controller recovers from).

Each test starts ``python -m mrnav_sim.bringup`` as a process on this module's ROS domain and waits for it
to exit (a generous hang guard, never a performance assertion), then reads ``metrics.json``, the summary and
the node logs.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from mrnav_controller.network.model_file import default_model_path
from mrnav_sim.model.scenario import load_scenario

from conftest import REPO
from rosutil import process_of

DATA = Path(__file__).parent / "data" / "graph"
OFFSET = DATA / "yaw_offset_by_wall.yaml"
HANG_GUARD = 240.0  # [s] only bounds a hang


def bringup(python_exe, ros_env, domain, out: Path, *args, plots: bool = False) -> tuple[int, str, dict]:
    """Run the launcher to its end (without figures unless ``plots``); returns (exit code, its output, metrics.json
    or {})."""
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(domain),
                           *([] if plots else ["--no-plots"]), "--quiet", *args], env=ros_env, cwd=REPO,
                          capture_output=True, text=True, timeout=HANG_GUARD)
    metrics_path = out / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    return proc.returncode, proc.stdout + proc.stderr, metrics


def _straight_start(tmp_path: Path, ros_env: dict) -> dict:
    """``ros_env`` with a config folder whose planner starts references along the path, not along the robot's
    heading (``start_along_heading: false``): the robot then starts off its reference by its start yaw's offset,
    which only a feedback controller corrects (with the default the reference leaves along the heading)."""
    config = tmp_path / "config"
    shutil.copytree(REPO / "config", config)
    with open(config / "planner.yaml", "a") as fh:
        fh.write("/planner_node:\n  ros__parameters:\n    start_along_heading: false\n")
    return {**ros_env, "MRNAV_CONFIG": str(config)}


def node_log(out: Path, node: str) -> str:
    """The log of the process that ran ``node`` (its own, or its container's with the other nodes' lines)."""
    return Path(process_of(out, node)[1]["log"]).read_text()


def node_exit(out: Path, metrics: dict, node: str) -> str:
    """How the process that ran ``node`` ended (``metrics.json`` ``node_exits``)."""
    return metrics["node_exits"][process_of(out, node)[0]]


def errors_after(out: Path, robot: str, t_from: float) -> float:
    """Largest map-frame position error [m] of ``robot`` from simulated time ``t_from`` [s] on (CSV)."""
    rows = np.genfromtxt(out / f"{robot}.csv", delimiter=",", names=True)
    late = rows[(rows["t"] >= t_from) & np.isfinite(rows["ex_map"])]
    assert len(late) > 50
    return float(np.max(np.hypot(late["ex_map"], late["ey_map"])))


def test_mernn_turns_back_onto_its_reference_from_a_yaw_offset(tmp_path, python_exe, ros_env, ros_domain_id):
    # The robot starts 0.35 rad off a straight reference (scenario start yaw). Open-loop feedforward ends a
    # metre off (next test); only feedback brings it back. --model with a copy of the shipped model: the
    # controller's log must name the copy, so the model that ran is the one asked for.
    model = tmp_path / "my_model.json"
    shutil.copyfile(default_model_path(), model)
    code, out, metrics = bringup(python_exe, _straight_start(tmp_path, ros_env), ros_domain_id, tmp_path / "run",
                                 "--scenario", str(OFFSET), "--model", str(model))
    assert code == 0, out
    assert metrics["failures"] == {} and metrics["collisions"] == []
    (robot,) = metrics["robots"]
    assert robot["reached_goal"] and robot["missed_deadlines"] == 0
    # Model-dependent bounds, a small multiple of the shipped model's figures (measured with the
    # domain-randomised model: largest |ey| 0.12 cm, |ex| 0.45 cm, both at the start; 0.014 cm after 5 s;
    # 0.004 cm at the goal; no homing step).
    assert robot["homing_steps"] <= 2
    assert robot["final_position_error_m"] <= 0.005
    assert robot["max_abs_error_y_m"] <= 0.01
    assert errors_after(tmp_path / "run", "robot1", 5.0) <= 0.005
    assert metrics["controller"] == {"name": "mernn", "model_file": str(model.resolve()),
                                     "model_sha256": hashlib.sha256(model.read_bytes()).hexdigest()}
    digest = hashlib.sha256(model.read_bytes()).hexdigest()[:16]
    assert (f"mernn controller for robot1, model {model.resolve()} (sha256 {digest}, layout ik_errors)"
            in node_log(tmp_path / "run", "controller_robot1"))
    # the run folder says what was run: its scenario, as read (the nodes read the file given)
    record, given = load_scenario(tmp_path / "run" / "scenario.yaml"), load_scenario(OFFSET)
    assert record.robots == given.robots and record.obstacles == given.obstacles and record.name == given.name


def test_feedforward_from_the_offset_drives_into_the_wall(tmp_path, python_exe, ros_env, ros_domain_id):
    # The same start with --controller feedforward: the 0.35 rad heading error is never corrected, the robot
    # crosses the wall 0.5 m away (contact: exit 1, in metrics.json and the summary) and, once fault_distance (1 m)
    # off its path, is stopped as lost (FAULT, zero speed) instead of homing blindly through the wall again.
    code, out, metrics = bringup(python_exe, _straight_start(tmp_path, ros_env), ros_domain_id, tmp_path / "run",
                                 "--scenario", str(OFFSET), "--controller", "feedforward")
    assert code == 1, out
    assert [(c["kind"], c["robots"]) for c in metrics["collisions"]] == [("robot-wall", ["robot1"])]
    contact = metrics["collisions"][0]
    # Hand estimate: 0.35 rad off at up to 0.15 m/s, the centre must lose 0.5 - 0.15 m of y: about 1 m of path.
    assert 3.0 < contact["t_s"] < 15.0 and contact["depth_m"] > 0.1
    assert "robot-wall contact of robot1" in metrics["failures"]["collision"] and "MISSION FAILED" in out
    assert metrics["min_obstacle_clearance_m"] < 0
    (robot,) = metrics["robots"]
    assert robot["homing_steps"] == 0 and robot["missed_deadlines"] == 0 and not robot["reached_goal"]
    assert metrics["failures"]["robot1"].startswith("controller FAULT: lost: 1.00 m off its path"), metrics["failures"]
    assert 0.5 < robot["max_abs_error_y_m"] < 1.1  # it stopped there
    log = node_log(tmp_path / "run", "controller_robot1")
    assert "feedforward controller for robot1:" in log and "model" not in log.split("controller for robot1")[1][:20]


def test_timeout_expiring_ends_the_mission_with_exit_1(tmp_path, python_exe, ros_env, ros_domain_id):
    # The simulator pauses at 0.5 s and nobody resumes it: only --timeout can end the run.
    code, out, metrics = bringup(python_exe, ros_env, ros_domain_id, tmp_path / "run", "--scenario",
                                 str(DATA / "short_line.yaml"), "--pause-at", "0.5", "--timeout", "8")
    assert code == 1, out
    paused = "simulated time paused at t = 0.500 s" in node_log(tmp_path / "run", "sim")
    # On a machine too loaded to start one robot in 8 s the same limit ends the waiting for readiness instead.
    expected = "timeout: 8 s of wall-clock time" if paused else "not ready after 8 s"
    assert metrics["failures"]["mission"].startswith(expected), metrics["failures"]
    assert metrics["all_reached"] is False
    if paused:
        assert metrics["sim_time_s"] == pytest.approx(0.5)
        # the wall time is nearly all pause (0.5 s of lockstep take milliseconds), and the metrics say so
        assert 0.5 * metrics["wall_time_s"] < metrics["paused_wall_time_s"] <= metrics["wall_time_s"], metrics
        assert f"(of it {metrics['paused_wall_time_s']:.1f} s paused)" in out, out


def test_planner_failure_ends_the_mission_with_exit_1(tmp_path, python_exe, ros_env, ros_domain_id):
    code, out, metrics = bringup(python_exe, ros_env, ros_domain_id, tmp_path / "run", "--scenario",
                                 str(DATA / "enclosed_goal.yaml"), plots=True)
    assert code == 1, out
    assert "no path for robot robot1" in metrics["failures"]["planner"]
    # the planner node's report of it, and the figure drawn from it
    failure = json.loads((tmp_path / "run" / "plan_failure.json").read_text())
    assert failure["robot"] == "robot1" and failure["headline"] in metrics["failures"]["planner"], failure
    assert (failure["blocker"], failure["place"], failure["paths"], failure["timeout"]) == (None, None, {}, False)
    assert (tmp_path / "run" / "plan_failure.png").read_bytes()[:4] == b"\x89PNG"
    assert "figure: plan_failure.png (where the plan failed)" in out, out
    assert node_exit(tmp_path / "run", metrics, "planner") == "exited with code 3"
    # the planner's exit is said once: not again as that of the process it runs in (the composed graph)
    said = [k for k, v in metrics["failures"].items() if "exited with code 3" in v]
    assert said == ["planner"], metrics["failures"]
    # the progress line names the process with its nodes ("node graph exited with code 3" read as the whole graph)
    assert any(x.startswith("mrnav: the process graph (nodes planner, sim, ") and "exited with code 3" in x
               for x in out.splitlines()), out
    assert metrics["all_reached"] is False and metrics["sim_time_s"] == 0.0
    assert "planner: no path for robot robot1" in out


def test_unusable_model_is_a_controller_fault_before_the_start(tmp_path, python_exe, ros_env, ros_domain_id):
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "mrnav-mernn", "version": 1', encoding="utf-8")
    code, out, metrics = bringup(python_exe, ros_env, ros_domain_id, tmp_path / "run", "--scenario",
                                 str(REPO / "config" / "paper_three_robots.yaml"), "--model", str(broken))
    assert code == 1, out
    for robot in ("robot1", "robot2", "robot3"):  # every robot's reason, not only the first fault seen
        assert metrics["failures"][robot].startswith("controller FAULT before the start:"), metrics["failures"]
        assert "corrupt JSON" in metrics["failures"][robot]
    # said before the plan is made (the launcher checks the model as the controllers will), not only after it
    lines = out.splitlines()
    warned = [k for k, x in enumerate(lines) if x.startswith("mrnav: warning: the controllers will refuse their model")]
    assert warned and "corrupt JSON" in lines[warned[0]], out
    assert warned[0] < min(k for k, x in enumerate(lines) if x.startswith("mrnav: controller fault: ")), out
    # the progress line names the robots, one reason said once (it was the same message three times, unnamed)
    line = next(x for x in out.splitlines() if x.startswith("mrnav: controller fault: "))
    assert line.count("controller FAULT before the start") == 1 and "robot" in line.split(": controller FAULT")[0], line
    assert metrics["sim_time_s"] == 0.0 and metrics["all_reached"] is False
    # The controllers and the simulator end cleanly (the planner may be stopped before its handlers are set).
    assert node_exit(tmp_path / "run", metrics, "controller_robot1") == "exited with code 0"
    assert node_exit(tmp_path / "run", metrics, "sim") == "exited with code 0"


def test_a_split_launcher_alone_says_so_and_a_signal_before_the_start_is_an_interruption(
        tmp_path, python_exe, ros_env, ros_domain_id):
    """The controllers' launcher of a split graph with no planner or simulator on the domain says so after
    SPLIT_ALONE_HINT_S; Ctrl-C then ends it as an interruption (exit 1), not as robots that did not move."""
    import signal

    from mrnav_sim.launch.mission import SPLIT_ALONE_HINT_S

    out = tmp_path / "run"
    proc = subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(ros_domain_id),
                             "--only", "controllers", "--scenario", str(DATA / "short_line.yaml"),
                             "--no-bag", "--quiet", "--timeout", str(HANG_GUARD)],
                            env=ros_env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        for line in proc.stdout:  # (ends at the latest with the process, at --timeout)
            lines.append(line)
            if "no planner and no simulator of this run is seen" in line:
                proc.send_signal(signal.SIGINT)
                break
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    text = "".join(lines) + rest
    assert f"after {SPLIT_ALONE_HINT_S:.0f} s no planner and no simulator" in text, text
    assert f"ROS_DOMAIN_ID={ros_domain_id}" in text and "--domain-id" in text
    assert proc.returncode == 1, text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failures"]["mission"].startswith("interrupted (SIGINT/SIGTERM) before the start: plans 0/1"), \
        metrics["failures"]
    assert "Traceback" not in text
    results = next(line for line in text.splitlines() if line.startswith("results in"))
    assert "figures" not in results and not list(out.glob("*.png"))  # no step ran: no figure, none named


def test_realtime_runs_at_wall_clock_speed(tmp_path, python_exe, ros_env, ros_domain_id):
    scenario = load_scenario(DATA / "short_line.yaml")
    code, out, metrics = bringup(python_exe, ros_env, ros_domain_id, tmp_path / "run", "--scenario",
                                 str(DATA / "short_line.yaml"), "--realtime")
    assert code == 0, out
    assert "mode realtime" in node_log(tmp_path / "run", "sim")
    (robot,) = metrics["robots"]
    assert robot["reached_goal"] and robot["final_position_error_m"] <= 0.005 and robot["homing_steps"] <= 2
    assert robot["missed_deadlines"] == 0  # counted in lockstep only: realtime has no deadline
    assert metrics["collisions"] == [] and metrics["failures"] == {}
    # Realtime cannot run faster than the wall clock (load only makes it slower): lockstep runs this ~40x faster.
    assert metrics["sim_time_s"] > 0.6 / scenario.nominal_speed
    assert metrics["wall_time_s"] >= 0.9 * metrics["sim_time_s"]
