"""Whole-graph tests, launch_testing style: the real launcher and node processes on a private ROS domain.

A fixture starts ``python -m mrnav_sim.bringup`` as a process; a test node in
this process subscribes to the graph. Assertions wait on messages and on
conditions (with generous hang guards), never on fixed sleeps.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.node import Node

from mrnav_msgs.msg import ControllerStatus, SimStatus, WheelVelocities
from nav_msgs.msg import Odometry, Path as PathMsg
from std_srvs.srv import Trigger

from mrnav_sim.ros import topics
from mrnav_sim.launch.graph_layout import DEFAULT_COMPOSE
from mrnav_sim.ros.ros_conversions import time_seconds
from mrnav_sim.model.scenario import load_scenario
from rosutil import make_executor, process_of, spin_until
from figcheck import assert_plot

from conftest import CONFIG, REPO

PAPER = CONFIG / "paper_three_robots.yaml"
METRIC_KEYS = {"scenario", "all_reached", "collisions", "min_robot_separation_m", "min_obstacle_clearance_m",
               "sim_time_s", "wall_time_s", "real_time_factor", "makespan_s", "sum_of_costs_s", "robots",
               "paused_wall_time_s"}
ROBOT_KEYS = {"name", "reached_goal", "final_position_error_m", "max_abs_error_x_m", "max_abs_error_y_m",
              "max_abs_error_yaw_rad", "path_length_m", "planning_time_s", "max_abs_wheel_speed_mps",
              "missed_deadlines", "homing_steps", "arrival_time_s", "max_wheel_command_step_mps"}
HANG_GUARD = 240.0  # [s] only bounds a hang; never a performance assertion
MODES = (DEFAULT_COMPOSE, "none")  # the whole-graph tests run with the default composition and one process per node
PAUSE_AT = 3.0      # [s] simulated time at which the fault tests stop the simulator (--pause-at)
OBSERVE_AT = 0.1    # [s] the paper run pauses here until the test's observer has discovered the graph


class Observer(Node):
    """Test node recording what the graph publishes."""

    def __init__(self, context, robots):
        super().__init__("graph_test_observer", context=context)
        self.robots = robots
        self.plans: dict[str, PathMsg] = {}
        self.late_plans: dict[str, PathMsg] = {}
        self.odom = {r: [] for r in robots}      # (stamp, x, y)
        self.cmd = {r: [] for r in robots}       # (stamp, left, right)
        self.status: dict[str, ControllerStatus] = {}
        self.sim: SimStatus | None = None
        deep = topics.STREAM.__class__(depth=5000, reliability=topics.STREAM.reliability,
                                       durability=topics.STREAM.durability, history=topics.STREAM.history)
        for r in robots:
            self.create_subscription(PathMsg, f"/{r}/plan", lambda m, r=r: self.plans.__setitem__(r, m),
                                     topics.LATCHED)
            self.create_subscription(Odometry, f"/{r}/odom", lambda m, r=r: self.odom[r].append(
                (time_seconds(m.header.stamp), m.pose.pose.position.x, m.pose.pose.position.y)), deep)
            self.create_subscription(WheelVelocities, f"/{r}/wheel_cmd", lambda m, r=r: self.cmd[r].append(
                (time_seconds(m.header.stamp), m.left, m.right)), deep)
            self.create_subscription(ControllerStatus, f"/{r}/controller_status",
                                     lambda m, r=r: self.status.__setitem__(r, m), topics.LATCHED)
        self.create_subscription(SimStatus, topics.SIM_STATUS, lambda m: setattr(self, "sim", m), deep)
        self.start_client = self.create_client(Trigger, topics.SIM_START_SERVICE)

    def paused_at(self, t: float) -> bool:
        """True once the simulator reports itself stopped at the step of simulated time ``t`` [s]."""
        return (self.sim is not None and not self.sim.running
                and int(self.sim.step) == round(t / self.sim.sample_time))

    def resume(self, executor) -> None:
        """Call /mrnav/sim/start (resume after --pause-at) and wait for its answer."""
        spin_until(executor, self.start_client.service_is_ready, 60, "the simulator's start service")
        future = self.start_client.call_async(Trigger.Request())
        spin_until(executor, future.done, 60, "the simulator to resume")
        assert future.result().success, future.result().message

    def subscribe_late(self):
        """A second plan subscriber created after the plans were published (latched delivery)."""
        for r in self.robots:
            self.create_subscription(PathMsg, f"/{r}/plan", lambda m, r=r: self.late_plans.__setitem__(r, m),
                                     topics.LATCHED)

    def state(self, robot):
        s = self.status.get(robot)
        return None if s is None else s.state


@dataclass
class Run:
    proc: subprocess.Popen
    out: Path
    log: Path
    code: int | None = None
    stdout: str = ""
    extra: dict = field(default_factory=dict)

    def nodes(self) -> dict:
        path = self.out / "nodes.json"
        return json.loads(path.read_text()) if path.exists() else {}

    def wait(self, executor, timeout=HANG_GUARD):
        spin_until(executor, lambda: self.proc.poll() is not None, timeout, "the launcher to exit")
        self.code = self.proc.returncode
        self.stdout = self.log.read_text()
        return self.code


def launch(python_exe, ros_env, domain, out: Path, *extra) -> Run:
    out.mkdir(parents=True, exist_ok=True)
    log = out.parent / f"{out.name}-launcher.log"
    fh = open(log, "w")
    proc = subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(domain),
                             *extra], env=ros_env, stdout=fh, stderr=subprocess.STDOUT, cwd=REPO)
    fh.close()
    return Run(proc=proc, out=out, log=log)


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead for our purposes
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


@pytest.fixture(scope="module")
def paper_scenario():
    return load_scenario(PAPER)


@pytest.fixture(scope="module", params=MODES)
def compose_mode(request):
    return request.param


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory, python_exe, ros_env, ros_domain_id, paper_scenario, compose_mode):
    """One complete run of the paper mission in ``compose_mode``, observed from this process."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    obs = Observer(ctx, paper_scenario.robot_names)
    ex = make_executor(ctx, obs)
    # Composed, the mission can be over in about a second, before this observer has discovered the graph: the
    # simulator pauses at the first step until the observer sees every publisher it records (a pause changes
    # nothing in the run: the lockstep test compares with a run without one).
    run = launch(python_exe, ros_env, ros_domain_id, tmp_path_factory.mktemp("paper") / "out",
                 "--compose", compose_mode, "--pause-at", str(OBSERVE_AT))
    topics_seen = [f"/{r}/{t}" for r in paper_scenario.robot_names for t in ("odom", "wheel_cmd")]
    try:
        spin_until(ex, lambda: len(obs.plans) == 3 or run.proc.poll() is not None, HANG_GUARD, "three plans")
        obs.subscribe_late()
        spin_until(ex, lambda: len(obs.late_plans) == 3 or run.proc.poll() is not None, 30, "late plan delivery")
        spin_until(ex, lambda: obs.paused_at(OBSERVE_AT) and all(obs.count_publishers(t) for t in topics_seen)
                   or run.proc.poll() is not None, 60, "the graph paused and seen by the observer")
        if run.proc.poll() is None:
            obs.resume(ex)
        run.wait(ex)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
        ex.shutdown()
        obs.destroy_node()
        rclpy.shutdown(context=ctx)
    run.extra["observer"] = obs
    run.extra["mode"] = compose_mode
    return run


def test_plans_arrive_latched_in_map_from_start_to_goal(paper_run, paper_scenario):
    obs = paper_run.extra["observer"]
    for task in paper_scenario.robots:
        for plans in (obs.plans, obs.late_plans):
            path = plans[task.name]
            assert path.header.frame_id == "map"
            first, last = path.poses[0].pose.position, path.poses[-1].pose.position
            assert math.dist((first.x, first.y), task.start) < 1e-6
            assert math.dist((last.x, last.y), task.goal) < 1e-6
            stamps = [time_seconds(p.header.stamp) for p in path.poses]
            assert np.all(np.diff(stamps) > 0)


def test_odometry_and_commands_flow_with_consistent_stamps(paper_run, paper_scenario):
    obs = paper_run.extra["observer"]
    T = paper_scenario.sample_time
    limit = paper_scenario.robot.max_wheel_speed
    for r in paper_scenario.robot_names:
        odom_steps = [round(s / T) for s, _, _ in obs.odom[r]]
        cmd_steps = [round(s / T) for s, _, _ in obs.cmd[r]]
        assert len(odom_steps) > 100 and len(cmd_steps) > 100
        # Simulated time: stamps are whole steps of T, odometry never goes back.
        assert all(abs(s - round(s / T) * T) < 1e-6 for s, _, _ in obs.odom[r])
        assert np.all(np.diff(odom_steps) >= 0)
        # Every command answers an odometry sample (the observer may lose a sample under load: allow 1 %). The
        # observer's discovery of the simulator races with the start, so compare from its first odometry sample.
        cmd_steps = [k for k in cmd_steps if k >= odom_steps[0]]
        assert len(cmd_steps) > 100
        assert len(set(cmd_steps) - set(odom_steps)) <= 0.01 * len(cmd_steps)
        assert max(max(abs(l), abs(rr)) for _, l, rr in obs.cmd[r]) <= limit + 1e-9
        # The launcher's record (one FleetStep per step): every step had its command, at uniform steps of T.
        rows = np.genfromtxt(paper_run.out / f"{r}.csv", delimiter=",", names=True)
        assert np.allclose(np.diff(rows["t"]), T)
        assert np.all(np.isfinite(rows["v_left_cmd"][:-1])) and np.all(np.isfinite(rows["v_right_cmd"][:-1]))


def test_paper_mission_completes(paper_run, paper_scenario):
    assert paper_run.code == 0, paper_run.stdout
    metrics = json.loads((paper_run.out / "metrics.json").read_text())
    assert METRIC_KEYS <= set(metrics)
    assert metrics["scenario"] == paper_scenario.name
    assert metrics["all_reached"] is True
    assert metrics["collisions"] == []
    assert metrics["failures"] == {}
    min_sep = 2 * paper_scenario.robot.radius + paper_scenario.clearance
    assert metrics["min_robot_separation_m"] >= min_sep - 0.02
    assert metrics["min_obstacle_clearance_m"] > 0.0
    assert metrics["sim_time_s"] > 10 and metrics["wall_time_s"] > 0
    assert 0.0 <= metrics["paused_wall_time_s"] <= metrics["wall_time_s"]  # the pause at OBSERVE_AT, if seen
    # which controller drove, and its model (the shipped one: no file named)
    from mrnav_controller.network.model_file import default_model_path

    shipped = hashlib.sha256(default_model_path().read_bytes()).hexdigest()
    assert metrics["controller"] == {"name": "mernn", "model_file": None, "model_sha256": shipped}, metrics["controller"]
    # the last progress line is the state the run ended in, at the simulated time and pace the results give
    last = re.findall(r"^(?:mrnav: )?t = +(\d+\.\d) s +x +(\d+\.\d) real time", paper_run.stdout, flags=re.M)[-1]
    assert last == (f"{metrics['sim_time_s']:.1f}", f"{metrics['real_time_factor']:.1f}"), (last, paper_run.stdout)
    for r in metrics["robots"]:
        assert ROBOT_KEYS <= set(r)
        assert r["reached_goal"] is True
        # Bounds a small multiple of what the shipped (domain-randomised) model measures. The position bounds
        # depend on the model; the yaw error is mostly the chord-versus-tangent heading of the reference itself.
        assert r["final_position_error_m"] <= 0.001                                  # measured 0.005 cm
        assert r["max_abs_error_x_m"] <= 0.005 and r["max_abs_error_y_m"] <= 0.005  # measured 0.01 cm
        assert r["max_abs_error_yaw_rad"] <= 0.07                                    # measured 0.045 rad
        assert r["max_abs_wheel_speed_mps"] <= paper_scenario.robot.max_wheel_speed
        assert r["missed_deadlines"] == 0
        assert r["homing_steps"] == 0  # the MERNN ends on the goal: the go-to-goal law never drives
        assert r["path_length_m"] > 0 and r["planning_time_s"] > 0
    # Every node ran, was measured and ended cleanly (processes: one per node, or containers).
    controllers = {f"controller_{n}" for n in paper_scenario.robot_names}
    nodes = set(paper_run.nodes())
    assert nodes == {"none": {"planner", "sim", *controllers}, "controllers": {"planner", "sim", "controllers"},
                     "all": {"graph"}}[paper_run.extra["mode"]]
    assert {m for n in paper_run.nodes().values() for m in n["members"]} == {"planner", "sim", *controllers}
    assert metrics["node_exits"] == {n: "exited with code 0" for n in nodes}
    assert set(metrics["node_peak_rss_mb"]) == nodes and set(metrics["node_cpu_s"]) == nodes
    assert all(20.0 < mb < 2000.0 for mb in metrics["node_peak_rss_mb"].values()), metrics["node_peak_rss_mb"]
    assert all(cpu > 0.0 for cpu in metrics["node_cpu_s"].values()), metrics["node_cpu_s"]
    for name in paper_scenario.robot_names:
        header = (paper_run.out / f"{name}.csv").read_text().splitlines()[0]
        assert header.startswith("t,x_ref,y_ref,yaw_ref,x,y,yaw,v_left_cmd,v_right_cmd")
        # the largest change of a wheel command from one step to the next, as the robot's rows show it (measured
        # 0.038 m/s on the paper mission: its references' speed ramps on curves)
        rows = np.genfromtxt(paper_run.out / f"{name}.csv", delimiter=",", names=True)
        step = np.nanmax(np.abs(np.diff(np.column_stack([rows["v_left_cmd"], rows["v_right_cmd"]]), axis=0)))
        got = next(r for r in metrics["robots"] if r["name"] == name)["max_wheel_command_step_mps"]
        assert got == pytest.approx(float(step), abs=1e-6) and 0.0 < got <= 0.1
    for fig in ("fig07_plan.png", "fig12_paths.png", "fig13_15_errors.png", "fig16_wheel_speeds.png", "safety.png"):
        assert_plot(paper_run.out / fig, min_width=900, min_height=400)
    assert "Traceback" not in paper_run.stdout
    for log in (paper_run.out / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name


def test_each_controller_says_which_controller_and_model_ran(paper_run, paper_scenario):
    import hashlib

    from mrnav_controller.network.model_file import default_model_path

    shipped = default_model_path().resolve()
    digest = hashlib.sha256(shipped.read_bytes()).hexdigest()[:16]
    for name in paper_scenario.robot_names:
        log = Path(process_of(paper_run.out, f"controller_{name}")[1]["log"]).read_text()
        assert f"mernn controller for {name}, model {shipped} (sha256 {digest}, layout ik_errors)" in log, log


def test_every_process_keeps_its_ros_log_in_the_run_folder(paper_run):
    """rcl's log file of every process of the run (``python_<pid>_<time>.log``) is in ``logs/ros``, the launcher's
    too: before, they went to ``~/.ros/log`` (thousands of files on a shared machine)."""
    kept = {int(p.name.split("_")[1]) for p in (paper_run.out / "logs" / "ros").glob("python_*.log")}
    for name, info in paper_run.nodes().items():
        assert info["pid"] in kept, (name, info["pid"], sorted(kept))
    assert paper_run.proc.pid in kept, (paper_run.proc.pid, sorted(kept))


def test_lockstep_runs_are_identical(paper_run, paper_scenario, tmp_path, python_exe, ros_env, ros_domain_id):
    # Lockstep promises the same result whatever the machine's load, and composition changes nothing but the
    # processes: a second run, in the other mode, must log the same numbers.
    other = "none" if paper_run.extra["mode"] != "none" else DEFAULT_COMPOSE
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, paper_scenario.robot_names,
                                        "--no-plots", "--compose", other)
    try:
        run.wait(ex)
    finally:
        _teardown(ctx, obs, ex, run)
    assert run.code == 0, run.stdout
    for name in paper_scenario.robot_names:
        first = (paper_run.out / f"{name}.csv").read_text().splitlines()
        second = (run.out / f"{name}.csv").read_text().splitlines()
        # The mission ends at the step the last robot arrived, whenever the launcher notices it: same rows, and the
        # final row (the final error) is never missing.
        assert len(first) > 100
        assert first == second, f"{name}: the two lockstep runs differ"
    assert (json.loads((paper_run.out / "metrics.json").read_text())["sim_time_s"]
            == json.loads((run.out / "metrics.json").read_text())["sim_time_s"])
    # Identical only because no step waited out its deadline in either run (a miss would change the run).
    for out in (paper_run.out, run.out):
        assert _missed(out) == {n: 0 for n in paper_scenario.robot_names}


def _missed(out: Path) -> dict[str, int]:
    """Per robot, the lockstep steps whose command missed the deadline, from ``metrics.json``."""
    return {r["name"]: r["missed_deadlines"] for r in json.loads((out / "metrics.json").read_text())["robots"]}


def _start_observed(tmp_path, python_exe, ros_env, domain, robots, *extra):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    obs = Observer(ctx, robots)
    ex = make_executor(ctx, obs)
    run = launch(python_exe, ros_env, domain, tmp_path / "out", *extra)
    return ctx, obs, ex, run


def _run_to_end(tmp_path, python_exe, ros_env, domain, robots, *extra):
    """Run bringup with ``extra`` arguments to its end under an observer; return (exit code, run)."""
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, domain, robots, *extra)
    try:
        code = run.wait(ex)
    finally:
        _teardown(ctx, obs, ex, run)
    return code, run


def _teardown(ctx, obs, ex, run):
    import rclpy

    if run.proc.poll() is None:
        run.proc.kill()
        run.proc.wait()
    ex.shutdown()
    obs.destroy_node()
    rclpy.shutdown(context=ctx)


def _pause(ex, obs, run, robots):
    """Wait until the simulator (started with --pause-at PAUSE_AT) stands at PAUSE_AT, every robot tracking."""
    spin_until(ex, lambda: obs.paused_at(PAUSE_AT) or run.proc.poll() is not None, HANG_GUARD,
               f"the simulator to pause at {PAUSE_AT} s")
    assert run.proc.poll() is None, run.log.read_text()
    spin_until(ex, lambda: all(obs.state(r) == ControllerStatus.TRACKING for r in robots), 30, "every robot tracking")


def _odom_since(ex, obs, robot: str, step: int):
    """The observer's latest odometry of ``robot``, once it has one of simulation step ``step`` or later.

    The simulator's status and odometry arrive on separate topics: under load the observer may hold a
    status of step k while its odometry is still some steps behind.
    """
    t = step * obs.sim.sample_time - 1e-9
    spin_until(ex, lambda: obs.odom[robot] and obs.odom[robot][-1][0] >= t, 60, f"{robot}'s odometry of step {step}")
    return obs.odom[robot][-1]


def _robot2_stops_and_the_run_ends(ex, obs, run, robots) -> int:
    """Wait for the watchdog to stop robot2, check that it stands still for 20 steps, return the exit code."""
    idx = robots.index("robot2")
    spin_until(ex, lambda: (obs.sim and obs.sim.watchdog_stopped[idx]) or run.proc.poll() is not None, 60,
               "the watchdog to stop robot2")
    step_then = obs.sim.step
    stopped_at = _odom_since(ex, obs, "robot2", step_then)
    spin_until(ex, lambda: obs.sim.step > step_then + 20 or run.proc.poll() is not None, 60, "20 more steps")
    assert math.dist(obs.odom["robot2"][-1][1:], stopped_at[1:]) < 1e-9
    return run.wait(ex)


def _only_robot2_failed(run) -> dict:
    """metrics.json of a run in which robot2 (only) lost its controller."""
    metrics = json.loads((run.out / "metrics.json").read_text())
    by_name = {r["name"]: r for r in metrics["robots"]}
    assert by_name["robot2"]["reached_goal"] is False
    assert by_name["robot1"]["reached_goal"] and by_name["robot3"]["reached_goal"]
    assert metrics["all_reached"] is False
    assert "robot2" in metrics["failures"] and not {"robot1", "robot3"} & set(metrics["failures"])
    return metrics


def _kill(ex, pid):
    os.kill(pid, signal.SIGKILL)
    spin_until(ex, lambda: not pid_alive(pid), 30, f"process {pid} to die")


def _csv_rows(path: Path, t_max: float) -> list[str]:
    """The rows of a ``<robot>.csv`` up to simulated time ``t_max`` [s]."""
    lines = path.read_text().splitlines()
    return [ln for ln in lines[1:] if float(ln.split(",")[0]) <= t_max + 1e-9]


def test_killed_controller_stops_its_robot_and_fails_the_mission(paper_run, tmp_path, python_exe, ros_env,
                                                                  ros_domain_id, paper_scenario):
    robots = paper_scenario.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--pause-at", str(PAUSE_AT), "--compose", "none")
    try:
        _pause(ex, obs, run, robots)
        # The fault at a known step: robot2's controller answered step 29 and never sees step 30.
        _kill(ex, run.nodes()["controller_robot2"]["pid"])
        obs.resume(ex)
        idx = robots.index("robot2")
        spin_until(ex, lambda: obs.sim.watchdog_stopped[idx], 60, "the watchdog to stop robot2")
        step_then = obs.sim.step
        stopped_at = _odom_since(ex, obs, "robot2", step_then)
        spin_until(ex, lambda: obs.sim.step > step_then + 20, 60, "20 more steps")
        assert math.dist(obs.odom["robot2"][-1][1:], stopped_at[1:]) < 1e-9
        code = run.wait(ex)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 1, run.stdout
    assert "robot2" in run.stdout and "SIGKILL" in run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    by_name = {r["name"]: r for r in metrics["robots"]}
    assert by_name["robot2"]["reached_goal"] is False
    assert by_name["robot1"]["reached_goal"] and by_name["robot3"]["reached_goal"]
    assert metrics["all_reached"] is False
    assert "SIGKILL" in metrics["failures"]["robot2"]
    # the --grace wait for a replacement (5 s of wall time) runs in realtime: a few simulated seconds past the last
    # arrival, not the hundred and more lockstep made of it (its pace is 20 to 50 times real time)
    last = max(by_name["robot1"]["arrival_time_s"], by_name["robot3"]["arrival_time_s"])
    assert metrics["sim_time_s"] < last + 30.0, (metrics["sim_time_s"], last)
    # robot2 stops on robot1's path: the planner takes it for a static obstacle and re-plans robot1 around it
    # (before, robot1 drove into it). No contact; exit 1 because a controller died.
    assert metrics["collisions"] == []
    need = 2 * paper_scenario.robot.radius + paper_scenario.clearance
    assert metrics["min_robot_separation_m"] >= need - 1e-3
    assert set(metrics["failures"]) == {"robot2"}
    planner_log = (run.out / "logs" / "planner.log").read_text()
    assert "robot2 stopped at" in planner_log and "robot1: new plan, re-planned around the stopped robot2" in planner_log
    assert "SIGKILL" in metrics["node_exits"]["controller_robot2"]
    # Deterministic to the step: last command for step 29 (t = 2.9 s); steps 30 to 34 wait out the deadline
    # (missed), at step 35 the command is 0.6 s old, more than the 0.5 s watchdog timeout, and robot2 stops.
    assert by_name["robot2"]["missed_deadlines"] == 5
    assert by_name["robot1"]["missed_deadlines"] == 0 and by_name["robot3"]["missed_deadlines"] == 0
    # Up to the pause the run is the undisturbed mission, row for row (the paused step's row differs in robot2's
    # command: its controller is killed before it sees that step's odometry); then robot2 stands where it was.
    before = PAUSE_AT - 0.05
    for name in robots:
        assert _csv_rows(run.out / f"{name}.csv", before) == _csv_rows(paper_run.out / f"{name}.csv", before)
    rows = np.genfromtxt(run.out / "robot2.csv", delimiter=",", names=True)
    after = rows[rows["t"] >= PAUSE_AT - 1e-9]
    assert len(after) > 20
    assert np.ptp(after["x"]) == 0.0 and np.ptp(after["y"]) == 0.0


@pytest.mark.parametrize("mode", MODES)
def test_exception_in_one_controller_stops_that_robot_only(tmp_path, python_exe, ros_env, ros_domain_id,
                                                           paper_scenario, mode):
    # robot2's controller raises in its odometry callback at t = 3 s (parameter inject_fault_at, set for that
    # node only through the params file): robot2 stops, the other robots, composed or not, finish their paths.
    config = tmp_path / "config"
    shutil.copytree(CONFIG, config)
    with open(config / "controller.yaml", "a") as fh:
        fh.write("/robot2/controller:\n  ros__parameters:\n    inject_fault_at: 3.0\n")
    robots = paper_scenario.robot_names
    env = {**ros_env, "MRNAV_CONFIG": str(config)}
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, env, ros_domain_id, robots, "--no-plots",
                                        "--compose", mode)
    try:
        code = _robot2_stops_and_the_run_ends(ex, obs, run, robots)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 1, run.stdout
    assert "fault injected at t = 3.0 s" in run.stdout and "robot2" in run.stdout
    assert len(run.nodes()) == {"none": 5, "controllers": 3, "all": 1}[mode]  # processes of the mode
    metrics = _only_robot2_failed(run)
    why = metrics["failures"]["robot2"]
    assert ("controller crashed" if mode != "none" else "exited with code 1") in why, why


def test_fresh_controller_makes_its_robot_plannable_again_and_resumes(tmp_path, python_exe, ros_env, ros_domain_id,
                                                             paper_scenario):
    # robot3 is the victim here: where it stands at PAUSE_AT no other robot passes (robot2 would be hit).
    robots = paper_scenario.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--grace", "120", "--pause-at", str(PAUSE_AT), "--compose", "none")
    fresh = None
    try:
        _pause(ex, obs, run, robots)
        node = run.nodes()["controller_robot3"]
        _kill(ex, node["pid"])
        obs.resume(ex)
        idx = robots.index("robot3")
        spin_until(ex, lambda: obs.sim.watchdog_stopped[idx], 60, "the watchdog to stop robot3")
        stopped_at = _odom_since(ex, obs, "robot3", obs.sim.step)
        with open(tmp_path / "fresh.log", "w") as log:
            fresh = subprocess.Popen(node["command"], env=ros_env, stdout=log, stderr=subprocess.STDOUT)
        spin_until(ex, lambda: not obs.sim.watchdog_stopped[idx], 60, "the watchdog to release robot3")
        spin_until(ex, lambda: math.dist(obs.odom["robot3"][-1][1:], stopped_at[1:]) > 0.2, 60,
                   "robot3 to move on")
        spin_until(ex, lambda: obs.state("robot3") == ControllerStatus.GOAL_REACHED, HANG_GUARD,
                   "robot3 to reach its goal")
        code = run.wait(ex)
    finally:
        if fresh is not None and fresh.poll() is None:
            fresh.send_signal(signal.SIGINT)
            fresh.wait(timeout=20)
        _teardown(ctx, obs, ex, run)
    task = paper_scenario.task("robot3")
    assert math.dist(obs.odom["robot3"][-1][1:], task.goal) < 0.05
    fresh_log = (tmp_path / "fresh.log").read_text()
    assert "Traceback" not in fresh_log
    # The planner takes the replacement's robot from where the simulator has it (not from an estimate) and plans
    # it from there to its goal: plannable again, the new plan starts at the pose where robot3 stands when released
    planner_log = (run.out / "logs" / "planner.log").read_text()
    got = re.search(r"robot3: [^;\n]+; plannable again from its actual pose \(([-0-9.]+), ([-0-9.]+)\) m", planner_log)
    assert got, planner_log[-2000:]
    # ... that is, where it was stopped: the replacement does not drive on the latched old plan, whose reference has
    # left the robot, but waits for the plan from there (before that guard it drove a few steps: 0.10 m seen once)
    start = (float(got.group(1)), float(got.group(2)))
    assert math.dist(start, stopped_at[1:3]) < 0.002, (start, stopped_at)
    assert "robot3: new plan, resumed from its actual pose" in planner_log
    # The resumed mission: every robot at its goal, no contact. A controller died, so the launcher still
    # reports it and exits 1 (the README's exit-1 list), with nothing else wrong.
    assert code == 1, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert metrics["all_reached"] is True and metrics["collisions"] == []
    assert set(metrics["failures"]) == {"robot3"} and "SIGKILL" in metrics["failures"]["robot3"]
    assert "SIGKILL" in metrics["node_exits"]["controller_robot3"]
    by_name = {r["name"]: r for r in metrics["robots"]}
    assert all(r["reached_goal"] for r in metrics["robots"])
    assert by_name["robot3"]["final_position_error_m"] <= 0.02
    assert by_name["robot3"]["missed_deadlines"] == 5  # steps 30 to 34, as in the kill test
    assert by_name["robot1"]["missed_deadlines"] == 0 and by_name["robot2"]["missed_deadlines"] == 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_sigint_ends_every_process_cleanly(tmp_path, python_exe, ros_env, ros_domain_id, paper_scenario, sig):
    """SIGINT (Ctrl-C) and SIGTERM (a service manager's stop) alike: exit 1, every node exits 0, nothing left."""
    robots = paper_scenario.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--pause-at", str(PAUSE_AT))
    try:
        _pause(ex, obs, run, robots)  # the mission cannot end before the signal
        pids = [n["pid"] for n in run.nodes().values()]
        run.proc.send_signal(sig)
        code = run.wait(ex, timeout=30)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 1, run.stdout  # interrupted before the goals: the mission did not complete
    assert "interrupted" in run.stdout
    assert not [p for p in pids if pid_alive(p)]
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert "interrupted" in metrics["failures"]["mission"]
    assert metrics["sim_time_s"] == pytest.approx(PAUSE_AT)
    assert not any(r["reached_goal"] for r in metrics["robots"])
    assert all(code == "exited with code 0" for code in metrics["node_exits"].values()), metrics["node_exits"]
    for log in (run.out / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log.name
    assert "Traceback" not in run.stdout


def test_invalid_scenario_exits_2_and_starts_no_node(tmp_path, python_exe, ros_env, ros_domain_id):
    bad = tmp_path / "bad.yaml"
    doc = yaml.safe_load(PAPER.read_text())
    doc["robots"][1]["name"] = doc["robots"][0]["name"]
    doc["sample_time"] = -0.1
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "run"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--scenario", str(bad), "--out", str(out),
                           "--domain-id", str(ros_domain_id)], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert "duplicate robot name 'robot1'" in proc.stderr and "sample_time: must be > 0" in proc.stderr
    assert not out.exists()  # no node started, nothing written


def test_hold_keeps_graph_alive_until_sigint(tmp_path, python_exe, ros_env, ros_domain_id, paper_scenario):
    robots = paper_scenario.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--hold")
    try:
        spin_until(ex, lambda: all(obs.state(r) == ControllerStatus.GOAL_REACHED for r in robots)
                   or run.proc.poll() is not None, HANG_GUARD, "every robot at its goal")
        spin_until(ex, lambda: "mission over" in run.log.read_text() or run.proc.poll() is not None, 60,
                   "the launcher to hold the graph")
        assert run.proc.poll() is None, run.log.read_text()
        # The graph lives on: odometry keeps coming, with the robots parked at their goals.
        # (A fast graph can leave the observer thousands of queued samples behind: wait until it catches up.)
        n = len(obs.odom["robot1"])
        goal = paper_scenario.task("robot1").goal
        spin_until(ex, lambda: len(obs.odom["robot1"]) >= n + 5
                   and math.dist(obs.odom["robot1"][-1][1:], goal) < 0.05, 60,
                   "odometry of robot1 parked at its goal while held")
        # Held in realtime, simulated time advances at the wall clock's pace: one /clock per T = 0.1 s.
        hz = subprocess.run([python_exe, "-m", "mrnav_sim.inspect.cli", "topic", "hz", "/clock", "--count", "1",
                             "--timeout", "20"], env=ros_env, capture_output=True, text=True, timeout=60)
        rate = re.search(r"^average rate: (\d+\.\d{3})$", hz.stdout, flags=re.M)
        assert hz.returncode == 0 and rate, hz.stdout + hz.stderr
        assert 2.0 < float(rate.group(1)) < 30.0, hz.stdout  # about 10 Hz (load slows or bunches it)
        # what the launcher tells another shell to export finds the graph: with the domain alone (the default
        # discovery range, SUBNET) the ros2 CLI listed none of its topics
        exports = re.search(r"'export (ROS_DOMAIN_ID=\d+ ROS_AUTOMATIC_DISCOVERY_RANGE=\w+)'", run.log.read_text())
        assert exports, run.log.read_text()
        shell = {k: v for k, v in ros_env.items() if not k.startswith("ROS_")}
        shell.update(kv.split("=", 1) for kv in exports.group(1).split())
        ros2 = Path(python_exe).parent / "ros2"
        cmd = [str(ros2), "topic", "list", "--no-daemon", "--spin-time", "3"] if ros2.exists() else \
            [python_exe, "-m", "mrnav_sim.inspect.cli", "topic", "list"]
        listed = subprocess.run(cmd, env=shell, capture_output=True, text=True, timeout=60)
        assert "/robot1/odom" in listed.stdout.split(), listed.stdout + listed.stderr
        # a held graph serves no goals (--serve does): a goal finds no action server, and robot1 stays parked
        sent = subprocess.run([python_exe, "-m", "mrnav_planner.goal", "--robot", "robot1", "2.0", "1.0",
                               "--domain-id", str(ros_domain_id), "--timeout", "3"], env=ros_env, capture_output=True,
                              text=True, timeout=60)
        assert sent.returncode == 3 and "serves no goals" in sent.stderr, sent.stdout + sent.stderr
        n = len(obs.odom["robot1"])
        spin_until(ex, lambda: len(obs.odom["robot1"]) >= n + 5, 60, "odometry of robot1 after the goal")
        assert math.dist(obs.odom["robot1"][-1][1:], goal) < 0.05
        pids = [node["pid"] for node in run.nodes().values()]
        run.proc.send_signal(signal.SIGINT)
        code = run.wait(ex, timeout=30)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 0, run.stdout
    assert "MISSION COMPLETE" in run.stdout
    assert not [p for p in pids if pid_alive(p)]
    assert _missed(run.out) == {n: 0 for n in robots}


def test_crossing_robots_keep_their_distance(tmp_path, python_exe, ros_env, ros_domain_id):
    # Four robots whose paths meet: the planner re-times or re-routes some of them, the graph must follow.
    crossing = load_scenario(CONFIG / "crossing_four_robots.yaml")
    code, run = _run_to_end(tmp_path, python_exe, ros_env, ros_domain_id, crossing.robot_names,
                            "--no-plots", "--scenario", str(CONFIG / "crossing_four_robots.yaml"))
    assert code == 0, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    plan = json.loads((run.out / "plan.json").read_text())
    # the conflict was resolved in space and time: some robot waits, starts later or takes another path
    # (a detour, a lane, a roundabout: "... instead of the first-choice path")
    assert any(r["start_delay_s"] > 0 or any(("waits" in n or "instead of the first-choice path" in n)
                                             for n in r["notes"]) for r in plan["robots"])
    assert metrics["collisions"] == []
    assert metrics["min_robot_separation_m"] >= 2 * crossing.robot.radius + crossing.clearance - 0.005
    assert all(r["reached_goal"] for r in metrics["robots"])
    assert _missed(run.out) == {n: 0 for n in crossing.robot_names}
