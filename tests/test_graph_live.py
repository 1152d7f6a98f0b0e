"""Whole-graph test of the live fleet: goals at run time through the action and goal_pose, on one run.

One ``bringup --serve`` run of the paper mission (lockstep, private domain). After the scenario's
mission every robot is parked; then, waiting on messages and conditions only:

* a goal inside an obstacle is rejected with its reason, and nothing moves;
* an action goal is reached, with feedback (distance decreasing) and a result;
* two robots given goals that cross, at the same moment: both reached, no contact;
* a goal canceled mid-way: the robot stops smoothly and holds;
* a second goal preempts the first (ABORTED "preempted"), the second is reached;
* a goal_pose message drives a robot there;
* ``mrnav-goal`` exits 2 for a refused goal and 0 for a reached one (feedback lines, the result);
* the commanded speed never changes by more per step than the acceleration limit allows at a plan take-over;
* metrics.json over the whole run: no contact.
"""
from __future__ import annotations

import json
import math
import re
import signal
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient

from mrnav_msgs.action import NavigateToPose
from mrnav_msgs.msg import ControllerStatus

from mrnav_sim.model.scenario import load_scenario
from rosutil import spin_until

from test_graph import HANG_GUARD, PAPER, _start_observed, _teardown

GOAL_TOLERANCE = 0.05  # [m] REACHED_DISTANCE of the goal server


class Goals:
    """Action clients of every robot, and what came back."""

    def __init__(self, obs, robots):
        self.obs = obs
        self.clients = {r: ActionClient(obs, NavigateToPose, f"/{r}/navigate_to_pose") for r in robots}
        self.feedback = {r: [] for r in robots}
        self.pose_pubs = {r: obs.create_publisher(PoseStamped, f"/{r}/goal_pose", 10) for r in robots}

    def send(self, ex, robot, x, y):
        goal = NavigateToPose.Goal()
        goal.pose.header.frame_id = "map"
        goal.pose.pose.position.x, goal.pose.pose.position.y = float(x), float(y)
        goal.pose.pose.orientation.w = 0.0  # all zero: no goal heading
        spin_until(ex, self.clients[robot].server_is_ready, 60, f"the action server of {robot}")
        fut = self.clients[robot].send_goal_async(goal, feedback_callback=lambda m: self.feedback[robot].append(
            m.feedback))
        spin_until(ex, fut.done, 60, f"the goal of {robot} to be accepted")
        handle = fut.result()
        assert handle.accepted
        return handle, handle.get_result_async()


def _set_realtime(ex, obs, on: bool) -> None:
    """Switch the simulator's pacing (real time or lockstep) and wait for its answer."""
    from std_srvs.srv import SetBool

    client = obs.create_client(SetBool, "/mrnav/sim/set_realtime")
    spin_until(ex, client.service_is_ready, 60, "the simulator's set_realtime service")
    fut = client.call_async(SetBool.Request(data=on))
    spin_until(ex, fut.done, 60, "the pacing switch")
    assert fut.result().success, fut.result().message
    obs.destroy_client(client)


def _xy(obs, robot):
    return np.array(obs.odom[robot][-1][1:])


def _wait_at(ex, obs, robot, goal):
    """Wait until the observer's latest odometry of ``robot`` is within the goal tolerance of ``goal`` (the
    result can overtake the odometry the observer still has to process)."""
    spin_until(ex, lambda: bool(obs.odom[robot]) and math.dist(_xy(obs, robot), goal) <= GOAL_TOLERANCE, 60,
               f"{robot} at {goal}")


def _max_speed_step(obs, robot, t_from, t_to, dt):
    """Largest change [m/s] of the commanded speed (mean of the two wheel commands) from one step to the next in
    [t_from, t_to] [s], over steps ``dt`` apart only (a step whose command the observer missed is left out)."""
    cmd = np.array([c for c in obs.cmd[robot] if t_from <= c[0] <= t_to])
    _, idx = np.unique(cmd[:, 0], return_index=True)
    cmd = cmd[np.sort(idx)]
    if len(cmd) < 2:
        return 0.0, []
    consecutive = np.abs(np.diff(cmd[:, 0]) - dt) < 1e-6
    d = np.where(consecutive, np.abs(np.diff(cmd[:, 1:].mean(axis=1))), 0.0)
    worst = np.argsort(d)[-5:]
    return float(d.max()), [(round(cmd[k + 1, 0], 2), round(d[k], 4), cmd[k, 1:].round(4).tolist(),
                             cmd[k + 1, 1:].round(4).tolist()) for k in worst]


def _acceleration_limit() -> float:
    """The planner's max_acceleration [m/s^2] as the graph runs it (config/planner.yaml)."""
    import yaml

    from mrnav_planner.config import PlannerConfig

    params = yaml.safe_load((PAPER.parent / "planner.yaml").read_text())["/**"]["ros__parameters"]
    return float(params.get("max_acceleration", PlannerConfig().max_acceleration))


def _goal_command(ex, python_exe, env, domain, robot, x, y, *extra):
    """Run ``python -m mrnav_planner.goal`` to its end while the test's executor spins; returns the result."""
    import subprocess

    proc = subprocess.Popen([python_exe, "-m", "mrnav_planner.goal", "--robot", robot, str(x), str(y),
                             "--domain-id", str(domain), *extra], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    spin_until(ex, lambda: proc.poll() is not None, HANG_GUARD, f"mrnav-goal for {robot}")
    out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def test_goal_command_without_server_exits_3_and_bad_arguments_2(python_exe, ros_env, ros_domain_id):
    import subprocess

    base = [python_exe, "-m", "mrnav_planner.goal"]
    none = subprocess.run([*base, "--robot", "robot1", "1", "2", "--domain-id", str(ros_domain_id), "--timeout", "2"],
                          env=ros_env, capture_output=True, text=True, timeout=120)
    assert none.returncode == 3 and "no action server /robot1/navigate_to_pose" in none.stderr, none.stderr
    bad = subprocess.run([*base, "--robot", "robot1", "1", "nan"], env=ros_env, capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and "finite" in bad.stderr, bad.stderr
    degrees = subprocess.run([*base, "--robot", "robot1", "1", "2", "--yaw", "90"], env=ros_env, capture_output=True,
                             text=True, timeout=120)
    assert degrees.returncode == 2 and "degrees given for radians" in degrees.stderr, degrees.stderr
    # Ctrl-C while it looks for the server (its node is on the domain): nothing was sent, nothing to cancel; exit 1
    # without a traceback
    import rclpy
    from rclpy.context import Context

    from rosutil import make_executor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    node = rclpy.create_node("goal_watcher", context=ctx)
    ex = make_executor(ctx, node)
    try:
        # SIGTERM (timeout, kill, a supervisor) as Ctrl-C: before, it ended the command where it stood, and a goal
        # accepted drove on
        for sig in (signal.SIGINT, signal.SIGTERM):
            waiting = subprocess.Popen([*base, "--robot", "robot1", "1", "2", "--domain-id", str(ros_domain_id),
                                        "--timeout", "60"], env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True)
            try:
                spin_until(ex, lambda: "mrnav_goal" in node.get_node_names(), HANG_GUARD,
                           "mrnav-goal's node on the domain")
                waiting.send_signal(sig)
                out, err = waiting.communicate(timeout=120)
            finally:
                if waiting.poll() is None:
                    waiting.kill()
            assert waiting.returncode == 1 and "interrupted before the goal was accepted" in err, (sig, out + err)
            assert "Traceback" not in err, err
            spin_until(ex, lambda: "mrnav_goal" not in node.get_node_names(), HANG_GUARD, "mrnav-goal's node gone")
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_live_fleet_serves_goals(tmp_path, python_exe, ros_env, ros_domain_id):
    scn = load_scenario(PAPER)
    robots = scn.robot_names
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, robots, "--no-plots",
                                        "--no-bag", "--serve")
    try:
        goals = Goals(obs, robots)
        spin_until(ex, lambda: all(obs.state(r) == ControllerStatus.GOAL_REACHED for r in robots)
                   or run.proc.poll() is not None, HANG_GUARD, "the scenario's mission to end")
        assert run.proc.poll() is None, run.log.read_text()
        # (an observer that matched the odometry late, when the mission ran fast, sees the parked robots after it)
        spin_until(ex, lambda: all(obs.odom[r] for r in robots), 60, "every robot's odometry")
        # serving in lockstep, the parked fleet steps at the realtime pace (the simulator's parked_realtime), not as
        # fast as it can: eventually at most 1.5 s of simulated time per second of wall time
        seen = []

        def paced() -> bool:
            seen.append((time.monotonic(), obs.odom["robot1"][-1][0]))
            before = [s for s in seen if s[0] <= seen[-1][0] - 1.0]
            return bool(before) and seen[-1][1] - before[-1][1] <= 1.5 * (seen[-1][0] - before[-1][0])
        spin_until(ex, paced, 60, "the parked fleet to step at the realtime pace")
        t_live = obs.odom["robot1"][-1][0]
        wall_live = time.monotonic()

        # 1. rejected: inside an obstacle (circle at (1.2, 1.5)), nothing moves
        for r in robots:
            _wait_at(ex, obs, r, scn.task(r).goal)
        before = _xy(obs, "robot2")
        _, res = goals.send(ex, "robot2", 1.2, 1.5)
        spin_until(ex, res.done, 60, "the rejection")
        r = res.result().result
        assert r.code == NavigateToPose.Result.REJECTED and "inside obstacles[5] (a circle)" in r.reason, r.reason
        spin_until(ex, lambda: obs.odom["robot2"][-1][0] > obs.odom["robot1"][-1][0] - 1e-9, 60, "robot2's odometry")
        assert np.allclose(_xy(obs, "robot2"), before, atol=1e-9)

        # 2. + 3. two robots given crossing goals at the same moment: robot1 (parked at (5.9, 1.1)) up and robot3
        # (parked at (5.6, 4.9)) down the same 1.7 m wide lane between an obstacle and the wall: they must pass
        _wait_at(ex, obs, "robot1", (5.9, 1.1))
        _wait_at(ex, obs, "robot3", (5.6, 4.9))
        # In real time for this step: in lockstep the few milliseconds between the two goals are simulated seconds
        # on a busy machine (robot1 could be through the lane before robot3 set off, with only two feedbacks)
        _set_realtime(ex, obs, True)
        h1, res1 = goals.send(ex, "robot1", 6.2, 4.0)
        h3, res3 = goals.send(ex, "robot3", 5.9, 1.8)
        spin_until(ex, lambda: res1.done() and res3.done(), HANG_GUARD, "both crossing goals")
        _set_realtime(ex, obs, False)
        for robot, res, goal in (("robot1", res1, (6.2, 4.0)), ("robot3", res3, (5.9, 1.8))):
            r = res.result().result
            assert r.code == NavigateToPose.Result.REACHED, (robot, r.reason)
            _wait_at(ex, obs, robot, goal)
            assert r.final_position_error <= GOAL_TOLERANCE
        fb = goals.feedback["robot1"]
        assert len(fb) >= 5
        assert fb[-1].distance_remaining < fb[0].distance_remaining - 1.0
        assert all(f.current_pose.header.frame_id == "map" for f in fb)
        assert fb[0].estimated_time_remaining > fb[-1].estimated_time_remaining
        # poses stamped with their odometry's simulated time (they were all stamped 0)
        from mrnav_sim.ros.ros_conversions import time_seconds

        stamps = [time_seconds(f.current_pose.header.stamp) for f in fb]
        assert stamps[0] > 0 and all(b > a for a, b in zip(stamps, stamps[1:])), stamps
        assert time_seconds(res1.result().result.final_pose.header.stamp) >= stamps[-1]

        # 4. cancel mid-way: robot2 heads for (1.0, 6.3); canceled once it has covered 0.3 m. Lockstep runs
        # tens of times faster than real time, faster than this observer may see it on a busy machine: the
        # simulator runs in real time for this step (its /mrnav/sim/set_realtime service), so the cancel lands
        # mid-way however late the observer is
        _set_realtime(ex, obs, True)
        start = _xy(obs, "robot2")
        far = np.array([1.0, 6.3])
        h2, res2 = goals.send(ex, "robot2", *far)
        spin_until(ex, lambda: np.linalg.norm(_xy(obs, "robot2") - start) > 0.3 or res2.done(), HANG_GUARD,
                   "robot2 to move")
        assert not res2.done(), res2.result().result.reason
        before_cancel = len(goals.feedback["robot2"])
        cancel = h2.cancel_goal_async()
        spin_until(ex, lambda: cancel.done() and res2.done(), 60, "the cancel")
        assert res2.result().result.code == NavigateToPose.Result.CANCELED
        # the feedback says when the time left is the stop's: never before the cancel was sent
        fb2 = goals.feedback["robot2"]
        assert before_cancel >= 1 and not any(f.stopping for f in fb2[:before_cancel])
        after = [bool(f.stopping) for f in fb2[before_cancel:]]  # (one or two may come before the server took it)
        assert after == sorted(after), after
        # it stops and holds: still (within 5 mm) over 3 s of simulated time, waiting on the odometry
        def still():
            rec = [o for o in obs.odom["robot2"] if o[0] >= obs.odom["robot2"][-1][0] - 3.0]
            return len(rec) >= 30 and np.ptp(np.array([o[1:] for o in rec]), axis=0).max() < 0.005
        spin_until(ex, still, 60, "robot2 to stand still after the cancel")
        held = np.array([o[1:] for o in obs.odom["robot2"] if o[0] >= obs.odom["robot2"][-1][0] - 3.0])
        stop = held[-1]
        # CANCELED once the stop is over: its final pose is where the robot holds (it was where it was at the cancel)
        final = res2.result().result.final_pose.pose.position
        assert math.dist((final.x, final.y), stop) < 0.005, ((final.x, final.y), stop)
        # short of the goal (how far short depends on how late this observer's cancel reaches the running graph)
        assert np.linalg.norm(stop - far) > GOAL_TOLERANCE
        assert math.dist(stop, start) > 0.3

        # 5. preemption (in real time too): robot2 to (6.3, 6.3), then to (4.5, 4.5) while on the way
        start = _xy(obs, "robot2")
        ha, resa = goals.send(ex, "robot2", 6.3, 6.3)
        spin_until(ex, lambda: np.linalg.norm(_xy(obs, "robot2") - start) > 0.2 or resa.done(), HANG_GUARD,
                   "robot2 to move")
        assert not resa.done(), resa.result().result.reason
        hb, resb = goals.send(ex, "robot2", 4.5, 4.5)
        # still in real time, so that the take-over comes while robot2 drives (not while it ends its start turn,
        # however late this observer is); lockstep again once the take-over window below has passed
        spin_until(ex, resa.done, HANG_GUARD, "the preempted goal of robot2")
        t_preempt = obs.odom["robot2"][-1][0]
        spin_until(ex, lambda: obs.odom["robot2"][-1][0] >= t_preempt + 4.0, 60, "4 s past the preemption")
        _set_realtime(ex, obs, False)
        spin_until(ex, lambda: resa.done() and resb.done(), HANG_GUARD, "both goals of robot2")
        assert resa.result().result.code == NavigateToPose.Result.ABORTED
        assert "preempted" in resa.result().result.reason
        assert resb.result().result.code == NavigateToPose.Result.REACHED, resb.result().result.reason
        _wait_at(ex, obs, "robot2", (4.5, 4.5))
        # the take-over in motion, from just before the switch through the smooth stop (at most 3 ramp times), the
        # turn in place and the start towards the new goal: the commanded speed changes per step by no more than
        # the planner's acceleration limit allows (max_acceleration x T; 0.25 m/s^2 x 0.1 s = 0.025 m/s)
        switch = float(re.search(r"robot2: new plan, goal \(4\.50, 4\.50\) from ([0-9.]+) s", "".join(
            p.read_text() for p in (run.out / "logs").glob("*.log"))).group(1))
        jump, where = _max_speed_step(obs, "robot2", switch - 0.2, switch + 6.0, scn.sample_time)
        assert jump <= _acceleration_limit() * scn.sample_time * (1.0 + 1e-3), (switch, where)

        # 6. goal_pose: robot3 to (6.2, 6.2), heading pi/2 (a final turn in place)
        msg = PoseStamped()
        msg.header.frame_id = "map"
        msg.pose.position.x, msg.pose.position.y = 6.2, 6.2
        msg.pose.orientation.z = msg.pose.orientation.w = math.sqrt(0.5)
        goals.pose_pubs["robot3"].publish(msg)
        nobody_pub = obs.create_publisher(PoseStamped, "/nobody/goal_pose", 10)  # a robot the graph does not have
        nobody_pub.publish(msg)
        spin_until(ex, lambda: math.dist(_xy(obs, "robot3"), (6.2, 6.2)) <= GOAL_TOLERANCE
                   and obs.state("robot3") == ControllerStatus.GOAL_REACHED, HANG_GUARD, "robot3 at the goal_pose")

        # 7. the command: mrnav-goal exits 2 for a refused goal, 0 once reached (it prints feedback and the result)
        bad = _goal_command(ex, python_exe, ros_env, ros_domain_id, "robot1", 1.2, 1.5)
        assert bad.returncode == 2 and "result: rejected" in bad.stdout, bad.stdout + bad.stderr
        # a robot the graph does not have: exit 3, naming the robots it serves goals for
        nobody = _goal_command(ex, python_exe, ros_env, ros_domain_id, "nobody", 1.0, 1.0, "--timeout", "5")
        assert nobody.returncode == 3 and "no robot 'nobody' there; the graph serves goals for robot1, robot2, " \
            "robot3" in nobody.stderr, nobody.stdout + nobody.stderr
        assert "final position error" not in bad.stdout, bad.stdout  # the robot never drove to a refused goal
        # with --no-wait it exits once the goal is checked: 2 refused, 0 planned (its first feedback)
        bad = _goal_command(ex, python_exe, ros_env, ros_domain_id, "robot1", 1.2, 1.5, "--no-wait")
        assert bad.returncode == 2 and "result: rejected" in bad.stdout, bad.stdout + bad.stderr
        planned = _goal_command(ex, python_exe, ros_env, ros_domain_id, "robot1", 5.9, 1.1, "--no-wait")
        assert planned.returncode == 0 and "planned: the robot drives to the goal" in planned.stdout, \
            planned.stdout + planned.stderr
        # a goal 3 m or more from wherever robot1 is on its way (it may be there already: lockstep outruns the
        # start of a command): it ends the one above, and its feedback comes once planned and once per second
        good = _goal_command(ex, python_exe, ros_env, ros_domain_id, "robot1", 3.0, 2.0)
        assert good.returncode == 0 and "result: reached" in good.stdout, good.stdout + good.stderr
        lines = [ln for ln in good.stdout.splitlines() if ln.startswith("feedback: robot1 at")]
        assert len(lines) >= 2, good.stdout
        out = good.stdout.splitlines()  # accepted first (a feedback can come before the acceptance's answer)
        assert out[0].startswith("accepted: robot1 to (3.000, 2.000)") and out[-1].startswith("result: reached"), \
            good.stdout
        _wait_at(ex, obs, "robot1", (3.0, 2.0))

        # 8. streamed goals (a followed target): 20 goals half a second of simulated time apart, each 1 cm on from
        # the last, in real time. Every re-plan started with a smooth stop, and robot1 hardly moved (0.25 m in 20 s
        # on the paper scene); now it drives on along its plan (the planner's log says so) and reaches the last one
        _set_realtime(ex, obs, True)
        streamed = [(2.2 - 0.01 * k, 2.2) for k in range(20)]
        t0, start, results = obs.odom["robot1"][-1][0], _xy(obs, "robot1"), []
        for k, goal in enumerate(streamed):
            spin_until(ex, lambda k=k: obs.odom["robot1"][-1][0] >= t0 + 0.5 * k, 60, f"the time of goal {k}")
            results.append(goals.send(ex, "robot1", *goal)[1])
        t_last = obs.odom["robot1"][-1][0]
        moved = float(np.sum(np.linalg.norm(np.diff([o[1:] for o in obs.odom["robot1"] if t0 <= o[0] <= t_last],
                                                    axis=0), axis=1)))
        spin_until(ex, results[-1].done, HANG_GUARD, "the last streamed goal")
        _set_realtime(ex, obs, False)
        assert results[-1].result().result.code == NavigateToPose.Result.REACHED, results[-1].result().result.reason
        _wait_at(ex, obs, "robot1", streamed[-1])
        log = "".join(p.read_text() for p in (run.out / "logs").glob("*.log"))
        # the goal_pose publisher of no robot (step 6) is said once in the planner's log: its goals go nowhere
        nobody = "a publisher on /nobody/goal_pose: no robot 'nobody' in scenario"
        assert log.count(nobody) == 1, log[-3000:]
        obs.destroy_publisher(nobody_pub)
        drove_on = len(re.findall(r"robot1: new plan, goal \([0-9.]+, 2\.20\) [^\n]*drives on to where its plan rests",
                                  log))
        assert drove_on >= 15, log[-3000:]
        # about 0.6 m at 0.15 m/s after its turn towards the goals; from a stop each time a few centimetres
        assert moved > 0.3 and math.dist(start, _xy(obs, "robot1")) > 0.7, (moved, t_last - t0)
        wall_live = time.monotonic() - wall_live
        run.proc.send_signal(signal.SIGINT)
        code = run.wait(ex)
    finally:
        _teardown(ctx, obs, ex, run)
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert metrics["collisions"] == [], metrics["collisions"]
    assert metrics["sim_time_s"] > t_live + 10.0  # the results cover the goals served after the mission
    assert metrics["wall_time_s"] > wall_live  # ... in wall time too (it was the mission's alone)
    assert metrics["min_robot_separation_m"] >= 2 * scn.robot.radius + scn.clearance - 1e-3
    # each robot is scored against its last served goal, not its scenario goal (it was 3 m off for robot1)
    by_name = {r["name"]: r for r in metrics["robots"]}
    for robot, goal in (("robot1", (2.01, 2.2)), ("robot2", (4.5, 4.5)), ("robot3", (6.2, 6.2))):
        r = by_name[robot]
        assert r["reached_goal"] and r["final_position_error_m"] <= GOAL_TOLERANCE, (robot, r)
        assert r["arrival_time_s"] is not None and r["arrival_time_s"] > t_live, (robot, r)
    assert metrics["makespan_s"] is not None
    # robot3's served goal had a heading: it is scored against it (its plan's final turn tells the launcher), and
    # the summary shows the column; the goals of mrnav-goal without --yaw have none
    assert by_name["robot3"]["final_yaw_error_rad"] is not None and abs(by_name["robot3"]["final_yaw_error_rad"]) \
        <= 0.05, by_name["robot3"]
    assert by_name["robot1"]["final_yaw_error_rad"] is None, by_name["robot1"]
    assert "final yaw err" in run.stdout, run.stdout
    # how each robot's last goal through the action ended (robot3's came on goal_pose, robot2's earlier one was
    # preempted: its last one reached)
    assert by_name["robot1"]["served_goal_result"] == "succeeded" and by_name["robot2"]["served_goal_result"] == \
        "succeeded", {n: r["served_goal_result"] for n, r in by_name.items()}
    assert code in (0, 1), run.stdout


TASKS = PAPER.parent / "tasks_paper_three_robots.yaml"


def test_task_list_two_tasks_per_robot(tmp_path, python_exe, ros_env, ros_domain_id):
    import yaml

    scn = load_scenario(PAPER)
    tasks = yaml.safe_load(TASKS.read_text())
    assert sorted(t["robot"] for t in tasks) == sorted(scn.robot_names * 2)
    ctx, obs, ex, run = _start_observed(tmp_path, python_exe, ros_env, ros_domain_id, scn.robot_names, "--no-plots",
                                        "--no-bag", "--tasks", str(TASKS))
    try:
        code = run.wait(ex)
    finally:
        _teardown(ctx, obs, ex, run)
    assert code == 0, run.stdout
    metrics = json.loads((run.out / "metrics.json").read_text())
    assert metrics["collisions"] == [] and metrics["all_reached"] is True
    # the last progress line is at the time the results end (the last task's end), not at a later step
    last = re.findall(r"^(?:mrnav: )?t = +(\d+\.\d) s", run.stdout, flags=re.M)[-1]
    assert last == f"{metrics['sim_time_s']:.1f}", (last, run.stdout)
    got = metrics["tasks"]
    assert [t["index"] for t in got] == list(range(len(tasks)))
    # the line saying a task is sent gives its yaw as the task table does (robot3's last task has one)
    assert "mrnav: task 5: robot3 to (6.20, 6.20, 1.57 rad) at t = " in run.stdout, run.stdout
    assert "mrnav: task 0: robot1 to (3.00, 2.00) at t = " in run.stdout, run.stdout
    for t, spec in zip(got, tasks):
        assert t["robot"] == spec["robot"] and t["goal"] == spec["goal"][:2]
        assert t["reached"] is True and t["result"] == "reached"
        assert t["final_position_error_m"] <= 0.02
        assert t["started_s"] >= spec.get("at", 0.0) - 1e-9
        assert t["started_s"] < t["arrival_s"] <= metrics["sim_time_s"] + 1e-9
    # a robot's second task starts only after its first one arrived
    for robot in scn.robot_names:
        first, second = [t for t in got if t["robot"] == robot]
        assert second["started_s"] >= first["arrival_s"] - 1e-9
    # the heading changes only as the wheels turn it, also where a robot's next task is planned (simulated time
    # paused): at most T (|v_left| + |v_right|) / wheel_base per step, the larger commands of the two rows
    for robot in scn.robot_names:
        rows = np.genfromtxt(run.out / f"{robot}.csv", delimiter=",", names=True)
        turn = np.abs(np.angle(np.exp(1j * np.diff(rows["yaw"]))))
        wheels = np.abs(rows["v_left_cmd"]) + np.abs(rows["v_right_cmd"])
        bound = scn.sample_time * np.maximum(wheels[1:], wheels[:-1]) / scn.robot.wheel_base + 1e-6
        k = int(np.argmax(turn - bound))
        assert turn[k] <= bound[k], f"{robot}: heading jumps {turn[k]:.3f} rad at t = {rows['t'][k]:.1f} s"
        # no wheel-command chatter where a re-planned robot slows down into a wait along a curve (robot2's second
        # task: 0.189 m/s in one step when the slow-down ran along the reference polyline; about 0.06 along the
        # spline through its vertices, the robots' other steps below 0.04)
        step = np.abs(np.diff(np.column_stack([rows["v_left_cmd"], rows["v_right_cmd"]]), axis=0)).max(axis=1)
        k = int(np.argmax(step))
        assert step[k] <= 0.1, f"{robot}: wheel commands change by {step[k]:.3f} m/s at t = {rows['t'][k + 1]:.1f} s"
        # the second task's plan carries only the last PLAN_HISTORY_S of the past, yet the run's reference is
        # whole (stitched from the plans) and tracked closely from t = 0 to the end
        assert np.all(np.isfinite(rows["x_ref"])) and np.max(np.hypot(rows["ex_map"], rows["ey_map"])) < 0.01, robot
    # the run ends with the last task: per-robot figures are against each robot's last goal
    by_name = {r["name"]: r for r in metrics["robots"]}
    assert all(by_name[r]["final_position_error_m"] <= 0.02 for r in scn.robot_names)
    # and against its last task's yaw (robot3's last task has one; the others' have none)
    for robot in scn.robot_names:
        yaw = [t for t in tasks if t["robot"] == robot][-1]["goal"][2:]
        yaw_error = by_name[robot]["final_yaw_error_rad"]
        assert (yaw_error is None) if not yaw else (yaw_error is not None and abs(yaw_error) <= 0.05), (robot, yaw_error)
    # (robot3's last task has a goal yaw: its final turn in place follows the arrival in position, about 2 s)
    assert metrics["sim_time_s"] <= max(t["arrival_s"] for t in got) + 5.0


def test_a_refused_last_task_leaves_its_robot_short_of_its_goal_and_the_run_ends_with_it(tmp_path, python_exe,
                                                                                          ros_env):
    """robot2's only task (at 30 s, after robot1 parked at its goal) is refused: too near robot1. The run is measured up
    to the refusal, not only to the last arrival, and robot2 is not reported at the goal its figures are against."""
    import subprocess

    import yaml

    path = tmp_path / "tasks.yaml"
    path.write_text(yaml.safe_dump([{"robot": "robot1", "goal": [3.0, 2.0]},
                                    {"robot": "robot2", "goal": [3.0, 2.1], "at": 30.0}]))
    out = tmp_path / "out"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--tasks", str(path), "--out", str(out),
                           "--no-plots"], env=ros_env, capture_output=True, text=True, timeout=HANG_GUARD)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    # the report from the bag says the same (it applies the same rule to the tasks the bag keeps)
    report = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(out), "--out", str(tmp_path / "report"),
                             "--no-plots"], capture_output=True, text=True, timeout=HANG_GUARD)
    assert report.returncode == 0, report.stdout + report.stderr
    assert json.loads((tmp_path / "report" / "metrics.json").read_text()) == metrics
    first, refused = metrics["tasks"]
    assert first["reached"] and not refused["reached"] and refused["result"] == "rejected", metrics["tasks"]
    assert first["arrival_s"] < 30.0 <= refused["started_s"] <= metrics["sim_time_s"] + 1e-9
    by_name = {r["name"]: r for r in metrics["robots"]}
    assert by_name["robot1"]["reached_goal"] and not by_name["robot2"]["reached_goal"]
    # robot2 never left its start: its figures (against the refused goal) and the task's say how far it is
    assert by_name["robot2"]["final_position_error_m"] > 2.0
    assert refused["final_position_error_m"] == pytest.approx(by_name["robot2"]["final_position_error_m"], abs=1e-6)
    assert metrics["all_reached"] is False and metrics["makespan_s"] is None
    assert list(metrics["failures"]) == ["task 1"], metrics["failures"]
    assert "task 1: robot2: rejected" in proc.stdout


@pytest.mark.parametrize("tasks, reason", [
    ([{"robot": "robot1", "goal": [3.0, 2.0]}, {"robot": "robot9", "goal": [3.0, 2.0]}], "task 1: robot 'robot9'"),
    ([{"robot": "robot1", "goal": [1.2, 1.5]}], "task 0: goal (1.200, 1.500) is inside obstacles[5] (a circle)"),
    ([{"robot": "robot1", "goal": [3.0, 2.0], "at": -1}], "task 0: at must be"),
    ([{"robot": "robot1", "goal": [3.0]}], "task 0: goal must be [x, y] or [x, y, yaw]"),
])
def test_invalid_task_list_exits_2_with_the_task_index(tmp_path, python_exe, ros_env, tasks, reason):
    import subprocess

    import yaml

    path = tmp_path / "tasks.yaml"
    path.write_text(yaml.safe_dump(tasks))
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--tasks", str(path), "--out",
                           str(tmp_path / "out"), "--no-bag"], env=ros_env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert reason in proc.stderr, proc.stderr
    assert "mrnav: scenario" not in proc.stdout  # nothing started
