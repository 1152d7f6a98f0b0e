"""The mrnav graph as a ROS 2 launch description: ``ros2 launch mrnav_sim mission.launch.py [ARG:=VALUE ...]``
(``make setup`` installs it in the venv's ament index) or ``ros2 launch launch/mission.launch.py ...``.

Starts the same node processes as ``python -m mrnav_sim.bringup``, with the same parameters
(the node list comes from the launcher itself, :meth:`mrnav_sim.launch.mission.Mission._node_specs`):
``planner_node``, ``sim_node`` and one ``controller_node`` per robot in the robot's namespace, plus
``start_gate``, which starts simulated time once every controller is ready and, when every robot
has arrived, switches the simulator to realtime (as ``bringup --hold`` does) and exits 0. Nothing here records or
reports: the graph runs until Ctrl-C, like any launch file (use ``bringup`` for results, figures and the bag), or with
``exit_when_done:=true`` until every robot has arrived (the launch then stops the graph and exits 0: for scripts),
unless a node exits with a non-zero code (the planner's 3 for a goal with no path): that stops the graph and the
launch exits 1, naming the node.

Launch arguments: ``scenario`` (YAML, default ``config/paper_three_robots.yaml``), ``out`` (folder of
the planner's ``plan.json``, default ``runs/launch``), ``seed`` (planner, default 0), ``realtime``
(``true`` for wall-clock pacing, default ``false``: lockstep), ``controller`` (``mernn``,
``kanayama`` or ``feedforward``; default from ``config/controller.yaml``), ``exit_when_done`` (``true``: stop the
graph and exit 0 once every robot has arrived; default ``false``: it stays up, parked, until Ctrl-C).

Nodes are started with ``launch.actions.ExecuteProcess`` (``launch_ros`` is not installable from
PyPI), each through :mod:`mrnav_sim.launch.with_parent` so that it ends with ``ros2 launch`` even when
that is stopped by SIGTERM; the domain is the environment's ``ROS_DOMAIN_ID``. Also usable from Python:
``launch.LaunchService`` / ``launch_testing`` (``tests/conformance/test_mission_launch.py``).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, ExecuteProcess, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration

ARGUMENTS = {
    "scenario": ("", "scenario YAML; empty: config/paper_three_robots.yaml"),
    "out": ("runs/launch", "folder of the planner's report plan.json"),
    "seed": ("0", "planner seed, >= 0"),
    "realtime": ("false", "true: wall-clock pacing; false: lockstep"),
    "controller": ("", "mernn | kanayama | feedforward (default: config/controller.yaml)"),
    "exit_when_done": ("false", "true: stop the graph and exit 0 once every robot has arrived; false: stay up until Ctrl-C"),
}


def problems(value: dict) -> list:
    """What is wrong with the launch arguments ``value`` ({name: text}), each said in its ``name:=`` form."""
    from mrnav_sim.launch.bringup import CONTROLLERS
    from mrnav_sim.model.scenario import ScenarioError, load_scenario

    out = []
    if value["scenario"]:
        try:
            load_scenario(Path(value["scenario"]).resolve())
        except ScenarioError as exc:
            out.append(f"scenario:={value['scenario']}: {'; '.join(exc.problems)}")
    folder = Path(value["out"])
    above = next((q for q in (folder, *folder.parents) if q.exists()), None)
    if above is not None and not above.is_dir():
        out.append(f"out:={value['out']}: {above} is a file, not a folder")
    if not value["seed"].strip().isdigit():
        out.append(f"seed:={value['seed']}: must be an integer >= 0")
    for name in ("realtime", "exit_when_done"):
        if value[name].lower() not in ("true", "false"):
            out.append(f"{name}:={value[name]}: must be true or false")
    if value["controller"] and value["controller"] not in CONTROLLERS:
        out.append(f"controller:={value['controller']}: must be one of {', '.join(CONTROLLERS)}")
    return out


def _graph(context) -> list:
    from mrnav_sim.launch.bringup import config_dir, parse_args
    from mrnav_sim.launch.mission import Mission
    from mrnav_sim.model.scenario import load_scenario

    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    # a misspelt name (scenaro:=...) is no argument of this file: upstream launch keeps it unused, and the default
    # mission would run in its place
    wrong = [f"{name}:={context.launch_configurations[name]}: not an argument of mission.launch.py (its arguments: "
             f"{', '.join(ARGUMENTS)})" for name in sorted(set(context.launch_configurations) - set(ARGUMENTS))]
    wrong += problems(value)
    if wrong:  # said in the launch file's terms, not as the launcher's command-line usage
        raise RuntimeError("mission.launch.py: " + "; ".join(wrong))
    config = config_dir()
    scenario_path = Path(value["scenario"] or config / "paper_three_robots.yaml").resolve()
    scenario = load_scenario(scenario_path)  # a bad scenario fails the launch with its message
    out = Path(value["out"]).resolve()
    out.mkdir(parents=True, exist_ok=True)
    # The launcher's own options (every default included), so that the node list is exactly bringup's.
    args = parse_args(["--scenario", str(scenario_path), "--seed", value["seed"],
                       *(["--realtime"] if value["realtime"].lower() == "true" else []),
                       *(["--controller", value["controller"]] if value["controller"] else [])])
    specs = Mission(scenario, scenario_path, out, config, args, stop=None)._node_specs()
    # each node dies with ros2 launch (this process), even on SIGTERM
    guard = [sys.executable, "-m", "mrnav_sim.launch.with_parent", str(os.getpid())]
    actions = [ExecuteProcess(cmd=[*guard, s.module, "--ros-args", *s.ros_args], name=s.name,
                              output="log", sigterm_timeout="5") for s in specs]
    gate = ExecuteProcess(cmd=[*guard, "mrnav_sim.launch.start_gate", "--ros-args", "-p",
                               f"scenario:={scenario_path}"], name="start_gate", output="screen")
    actions.append(gate)
    # a node that fails (the planner's exit 3: no path) ends the launch with exit 1; before, the others ran on
    # waiting for it until Ctrl-C
    handlers = [RegisterEventHandler(OnProcessExit(target_action=a, on_exit=_failed)) for a in actions]
    if value["exit_when_done"].lower() == "true":  # the gate exits 0 once every robot has arrived
        handlers.append(RegisterEventHandler(OnProcessExit(target_action=gate, on_exit=_done)))
    return actions + handlers


def _failed(event, context) -> None:
    """Fail the launch (exit 1, the node and its exit code said) when a node exits non-zero before a shutdown."""
    if event.returncode not in (0, None) and not context.is_shutdown:
        raise RuntimeError(f"mission.launch.py: {event.action.name} exited with code {event.returncode} (its log: "
                           f"the launch log folder); the graph is stopped")


def _done(event, context) -> list:
    """With ``exit_when_done:=true``: stop the graph (the launch then exits 0) once the start gate exits 0, every robot
    having arrived; a gate that failed is :func:`_failed`'s."""
    if event.returncode != 0 or context.is_shutdown:
        return []
    return [EmitEvent(event=Shutdown(reason="every robot reached its goal (exit_when_done:=true)"))]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in ARGUMENTS.items()),
        OpaqueFunction(function=_graph),
    ])
