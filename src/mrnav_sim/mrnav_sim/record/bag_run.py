"""A run as its bag keeps it: write the launcher's run data into a bag, and read a whole run back from one.

The messages hold the run: ``/mrnav/fleet_step`` every step's poses and commands, ``/<robot>/plan``
the timed references, ``/<robot>/controller_status`` who reached the goal and when,
``/mrnav/sim_status`` the missed deadlines. What no message carries is kept in the bag's
``custom_data`` (``metadata.yaml``) as strings:

``mrnav.scenario``
    the scenario YAML text of the run;
``mrnav.plan_report``
    the planner's report (``plan.json``), JSON;
``mrnav.run``
    JSON ``{"format": 1, "mission_end_sim_time_s", "wall_time_s", "failures", "node_exits",
    "node_peak_rss_mb", "node_cpu_s", "scored_goals", "tasks"}``: where the launcher ended the mission
    (simulated time [s]; the bag goes on a little longer, until the nodes stop), its wall time [s], what it
    saw of the processes, the goals it measured each robot against (``{robot: {"goal": [x, y], "goal_yaw":
    rad or null}}``: the scenario's, each robot's last task goal with ``--tasks``, where its last plan ends
    with ``--serve``) and, with ``--tasks``, ``metrics.json``'s ``tasks`` (what the launcher's task runner
    saw: which goal it sent when and how each ended; null otherwise), and ``map_from``, the index of the first of
    the scenario's obstacles that are its map's blocks (null without a map: the figures then draw the map of the
    bag's ``/map`` with those blocks outlined). Bags written before these keys are read as before (scored
    against the scenario, no tasks, the map's blocks drawn as obstacles). ``recovered`` is true in a bag that
``report --recover`` rebuilt after the launcher was killed (its wall time unknown, null).

:func:`read_run` decodes the bag with the ``rosbags`` reader from the definitions stored in the
bag itself (no ``mrnav_msgs`` needed) and rebuilds the robots' logs; :func:`run_metrics` makes
``metrics.json`` from them with the same function the launcher uses.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from mrnav_sim.ros import topics
from mrnav_sim.record.bag_file import BagWriter
from mrnav_sim.launch.homing_time import HomingTimer
from mrnav_sim.launch.metrics import add_goal_results, mission_metrics
from mrnav_sim.launch.task_list import last_reached
from mrnav_sim.ros.ros_conversions import path_arrays, time_seconds
from mrnav_sim.launch.run_log import RobotLog, stitch_reference
from mrnav_sim.model.scenario import Scenario, parse_scenario
from mrnav_sim.model.yaml_file import load_yaml

RUN_FORMAT = 1
HOMING, GOAL_REACHED = 3, 4  # mrnav_msgs/ControllerStatus states
LAUNCHER_KEYS = ("failures", "node_exits", "node_peak_rss_mb", "node_cpu_s", "paused_wall_time_s", "controller")
"""Keys of ``metrics.json`` that come from the launcher's view of the processes, not from messages."""


class BagRunError(Exception):
    """The folder is not a bag of an mrnav run (message for the user)."""


def write_run_data(writer: BagWriter, scenario_text: str, plan_report: dict, metrics: dict,
                   mission_end_sim_time_s: Optional[float], scored: Optional[Scenario] = None,
                   goal_results: Optional[dict] = None, map_from: Optional[int] = None) -> None:
    """Store the launcher's run data (see the module docstring) in an open bag; ``scored``: the scenario whose
    goals the metrics were measured against (default: the run's own)."""
    writer.set_custom_data("mrnav.scenario", scenario_text)
    writer.set_custom_data("mrnav.plan_report", json.dumps(plan_report))
    run = {"format": RUN_FORMAT, "mission_end_sim_time_s": mission_end_sim_time_s,
           "wall_time_s": metrics.get("wall_time_s"), **{k: metrics.get(k) for k in LAUNCHER_KEYS},
           "scored_goals": None if scored is None else {
               r.name: {"goal": [float(r.goal[0]), float(r.goal[1])], "goal_yaw": r.goal_yaw} for r in scored.robots},
           "tasks": metrics.get("tasks"), "goal_results": goal_results or None, "map_from": map_from,
           "recovered": bool(metrics.get("recovered", False))}
    writer.set_custom_data("mrnav.run", json.dumps(run))


def scored_scenario(scenario: Scenario, run: dict) -> Scenario:
    """The scenario with the goals the launcher measured each robot against (``mrnav.run``'s ``scored_goals``;
    the scenario itself when the bag does not say)."""
    goals = run.get("scored_goals") or {}
    return replace(scenario, robots=tuple(
        replace(r, goal=tuple(goals[r.name]["goal"]), goal_yaw=goals[r.name]["goal_yaw"]) if r.name in goals else r
        for r in scenario.robots))


@dataclass
class BagRun:
    """A run read back from its bag.

    Attributes
    ----------
    scenario : the run's scenario
    plan_report : the planner's report (``plan.json`` document)
    run : the launcher's run data (``mrnav.run``)
    logs : one :class:`RobotLog` per robot, cut at the mission's end
    reached : robot -> reached its goal (a GOAL_REACHED status up to the end)
    missed : robot -> missed deadlines (last ``/mrnav/sim_status`` up to the end)
    sim_time : simulated time of the mission [s]
    counts : topic -> messages in the bag
    homing_steps : robot -> steps under the go-to-goal law after its reference (as in ``metrics.json``)
    """

    scenario: Scenario
    plan_report: dict
    run: dict
    logs: list[RobotLog]
    reached: dict[str, bool]
    missed: dict[str, int]
    sim_time: float
    counts: dict[str, int] = field(default_factory=dict)
    homing_steps: dict[str, int] = field(default_factory=dict)


def find_bag(path: Path) -> Path:
    """The bag folder of ``path``: a run folder (``<run>/bag``), the bag folder itself, or a file in the bag folder
    (its ``metadata.yaml`` or ``bag.mcap``, the file viewers open)."""
    path = Path(path)
    if not path.exists():
        raise BagRunError(f"{path}: no such file or folder")
    if path.is_file() and (path.parent / "metadata.yaml").is_file():
        return path.parent
    for candidate in (path, path / "bag"):
        if (candidate / "metadata.yaml").is_file():
            return candidate
    unclosed = next((m for m in (path, path / "bag.mcap", path / "bag" / "bag.mcap") if m.is_file()
                     and m.name == "bag.mcap"), None)  # the launcher's bag file
    if unclosed is not None and unclosed.stat().st_size == 0:
        raise BagRunError(f"{unclosed}: an empty bag that was never closed (the launcher was killed before any of it "
                          f"reached the disk); its run cannot be re-made")
    if unclosed is not None:  # the launcher writes metadata.yaml when it closes the bag, after the mission
        raise BagRunError(f"{unclosed}: a bag that was never closed (no metadata.yaml beside it: the launcher was "
                          f"killed, e.g. by SIGKILL, before the end of the run); python -m mrnav_sim.report RUN_DIR --recover "
                          f"recovers its messages up to the kill and re-makes the results from them")
    if path.is_file():
        raise BagRunError(f"{path}: not a file of a rosbag2 (no metadata.yaml beside it); give a run folder, its bag/ "
                          f"folder, or the bag's metadata.yaml or bag.mcap")
    raise BagRunError(f"{path}: no rosbag2 here (neither {path}/metadata.yaml nor {path}/bag/metadata.yaml)")


def read_run(path: Path) -> BagRun:
    """Read a run from its bag (a run folder or its ``bag/``).

    Raises
    ------
    BagRunError
        When there is no bag, it cannot be read, or it lacks mrnav's run data.
    """
    from rosbags.highlevel import AnyReader

    bag = find_bag(path)
    try:
        reader = AnyReader([bag])
        reader.open()
    except Exception as exc:  # rosbags raises several types for damaged bags
        raise BagRunError(f"{bag}: cannot read the bag: {exc}") from None
    try:
        meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        custom = meta.get("custom_data") or {}
        if "mrnav.run" not in custom or "mrnav.scenario" not in custom:
            raise BagRunError(f"{bag}: not a bag of an mrnav run (no mrnav.run / mrnav.scenario custom data)")
        run = json.loads(custom["mrnav.run"])
        plan_report = json.loads(custom.get("mrnav.plan_report") or "{}")
        scenario = parse_scenario(load_yaml(custom["mrnav.scenario"]), f"{bag} (mrnav.scenario)")  # (as written)
        return _rebuild(reader, scenario, plan_report, run)
    finally:
        reader.close()


def _rebuild(reader, scenario: Scenario, plan_report: dict, run: dict) -> BagRun:
    names = scenario.robot_names
    dt = scenario.sample_time
    poses: dict[str, dict[int, tuple]] = {n: {} for n in names}
    cmds: dict[str, dict[int, tuple]] = {n: {} for n in names}
    odom: dict[str, dict[int, tuple]] = {n: {} for n in names}
    refs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    goal_time: dict[str, float] = {}
    homing = {n: HomingTimer() for n in names}
    sim_status = None
    last_step = 0
    end = run.get("mission_end_sim_time_s")
    occupancy = None
    wanted = {topics.FLEET_STEP, topics.SIM_STATUS, topics.MAP, *(f"/{n}/{t}" for n in names
                                                      for t in (topics.PLAN, topics.CONTROLLER_STATUS))}
    conns = [c for c in reader.connections if c.topic in wanted]
    for conn, _t, raw in reader.messages(connections=conns):
        msg = reader.deserialize(raw, conn.msgtype)
        topic = conn.topic
        if topic == topics.FLEET_STEP:
            k = int(msg.step)
            for i, name in enumerate(msg.robot_names):
                if name in poses:
                    poses[name][k] = (msg.x[i], msg.y[i], msg.yaw[i])
                    cmds[name][k] = (msg.left_cmd[i], msg.right_cmd[i])
                    if len(getattr(msg, "odom_x", ())) == len(msg.robot_names):  # the odometry's estimate
                        odom[name][k] = (msg.odom_x[i], msg.odom_y[i], msg.odom_yaw[i])
            last_step = max(last_step, k + 1)
        elif topic == topics.SIM_STATUS:
            sim_status = msg  # the launcher, too, takes the last one it received
            last_step = max(last_step, int(msg.step))
        elif topic == topics.MAP:
            occupancy = _occupancy(msg)
        else:
            name, kind = topic.strip("/").split("/", 1)
            if kind == topics.PLAN and msg.poses:
                _, t, xy, yaw = path_arrays(msg)
                refs[name] = stitch_reference(refs.get(name), (t, np.column_stack([xy, yaw])))  # as the launcher
            elif kind == topics.CONTROLLER_STATUS:
                homing[name].update(int(msg.state) == HOMING, time_seconds(msg.header.stamp))
                if int(msg.state) == GOAL_REACHED and name not in goal_time:
                    goal_time[name] = time_seconds(msg.header.stamp)
    logs = [RobotLog.from_steps(n, dt, poses[n], cmds[n], refs.get(n), odom[n]) for n in names]
    sim_time = end if end is not None else last_step * dt
    if end is not None:
        logs = [log.until(end) for log in logs]
    reached = {n: n in goal_time and (end is None or goal_time[n] <= end + 1e-9) for n in names}
    missed = {} if sim_status is None else {n: int(m) for n, m in zip(sim_status.robot_names,
                                                                       sim_status.missed_deadlines)}
    counts = {c.topic: c.msgcount for c in reader.connections}
    if occupancy is not None and run.get("map_from") is not None:  # the figures draw the map, its blocks outlined
        scenario = replace(scenario, occupancy=occupancy, map_from=int(run["map_from"]))
    return BagRun(scenario=scenario, plan_report=plan_report, run=run, logs=logs, reached=reached, missed=missed,
                  sim_time=sim_time, counts=counts, homing_steps={n: homing[n].steps(dt, sim_time) for n in names})


def _occupancy(msg):
    """The map of a ``nav_msgs/OccupancyGrid`` message (as the planner publishes a scenario's map on ``/map``)."""
    from mrnav_sim.model.occupancy_map import OccupancyMap

    info = msg.info
    values = np.asarray(msg.data, dtype=np.int8).reshape(int(info.height), int(info.width))
    return OccupancyMap(source=topics.MAP, values=values, resolution=float(info.resolution),
                        origin=(float(info.origin.position.x), float(info.origin.position.y)))


def run_metrics(run: BagRun) -> dict[str, Any]:
    """``metrics.json`` of a run read from its bag: the launcher's computation on the bag's messages, against the
    goals the launcher measured (a task list's last goals, the goals served), with its tasks."""
    wall = run.run.get("wall_time_s") or 0.0
    reached = dict(run.reached)
    if run.run.get("tasks") is not None:  # a robot whose last task was not reached is not at its measured goal
        for name, ok in last_reached((t["robot"], t["reached"]) for t in run.run["tasks"]).items():
            reached[name] = reached.get(name, False) and ok
    metrics = mission_metrics(scored_scenario(run.scenario, run.run), run.logs, reached, run.plan_report,
                              run.missed, run.sim_time, wall, run.homing_steps, task_run=run.run.get("tasks") is not None)
    if run.run.get("tasks") is not None:  # as the launcher adds them (see launch/mission.py)
        metrics["tasks"] = run.run["tasks"]
        metrics["all_reached"] = bool(metrics["all_reached"] and all(t["reached"] for t in metrics["tasks"]))
    for key in LAUNCHER_KEYS:
        if run.run.get(key) is not None:
            metrics[key] = run.run[key]
    if run.run.get("recovered"):  # the launcher was killed (report --recover): no wall time, and who did not arrive
        metrics["wall_time_s"] = metrics["real_time_factor"] = None
        metrics["failures"] = dict(metrics.get("failures") or {})
        for r in metrics["robots"]:
            if not r["reached_goal"]:
                metrics["failures"].setdefault(r["name"], "did not reach its goal before the launcher was killed")
    return add_goal_results(metrics, run.run.get("goal_results"))
