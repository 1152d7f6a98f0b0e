"""``python -m mrnav_sim.bringup``: run a whole mrnav mission as a real ROS 2 node graph.

Starts the planner node, one controller node per robot (in the robot's
namespace) and the simulator node, on a private ROS domain with discovery kept
on this host, all on simulated time. ``--compose`` chooses the processes:
``all`` (default) runs every node in one process on one executor,
``controllers`` only the controller nodes, ``none`` one process per node.
``--only``/``--robots`` start a part of the graph, so that the rest can run on
another host (same ``--domain-id``, ``--discovery subnet`` or ``ROS_STATIC_PEERS``);
the launcher that runs the simulator starts simulated time once every robot,
local or remote, has its plan and a ready controller. Parameters come from the
ROS 2 params files in ``config/`` (``--ros-args --params-file``). In lockstep
(default) simulated time starts only when every robot has its plan and its
controller is ready, then runs as fast as the graph answers.

Output folder (``--out``, default ``runs/<date>-<time>-<scenario>/``):
``metrics.json``, ``<robot>.csv`` (t, reference pose, pose, wheel commands,
errors), ``plan.json`` (the planner's report), figures ``fig07_plan.png``,
``fig12_paths.png``, ``fig13_15_errors.png``, ``fig16_wheel_speeds.png``, ``safety.png``
(a failed plan: ``plan_failure.json`` and its figure ``plan_failure.png`` instead),
``nodes.json`` (pid and command of every node),
``logs/`` with every node's output and ``bag/``, a rosbag2 (MCAP) of every
topic (``--no-bag`` leaves it out; ``python -m mrnav_sim.report DIR`` re-makes
the results from it). A folder that holds a run is refused unless
``--overwrite``.

``--tasks FILE`` replaces the scenario's goals by a task list
(:mod:`mrnav_sim.launch.task_list`), sent to the planner's ``/<robot>/navigate_to_pose`` actions;
``--serve`` keeps the graph serving goals after the mission.

Exit codes: 0 every robot reached its goal (every task) with no collision; 1 the mission
failed (the summary says which robot and why); 2 invalid scenario or task list, unusable
output folder, or a ROS domain that another run holds (no node is started).
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
from pathlib import Path
from typing import Optional

from mrnav_sim.launch.scenario_arg import add_scenario_args, resolve_scenario
from mrnav_sim.launch.graph_layout import COMPOSE_MODES, DEFAULT_COMPOSE, PARTS

REPO_CONFIG = Path(__file__).resolve().parents[4] / "config"


def config_dir() -> Path:
    """The ``config/`` folder: $MRNAV_CONFIG, else the repository's (source checkout)."""
    return Path(os.environ.get("MRNAV_CONFIG", REPO_CONFIG))


CONTROLLERS = ("mernn", "kanayama", "feedforward")
"""The ``--controller`` choices (mrnav_controller.control.controllers.CONTROLLERS; this package does not import it)."""


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    cfg = config_dir()
    p = argparse.ArgumentParser(prog="python -m mrnav_sim.bringup", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scenario_args(p, "scenario YAML (default: config/paper_three_robots.yaml)", cfg / "paper_three_robots.yaml")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: a new folder under runs/)")
    p.add_argument("--realtime", action="store_true", help="run at wall-clock speed instead of lockstep")
    p.add_argument("--hold", action="store_true",
                   help="keep the graph alive after the mission (robots parked, realtime) until Ctrl-C")
    p.add_argument("--tasks", type=Path, default=None, metavar="FILE",
                   help="YAML list of tasks {robot, goal: [x, y] or [x, y, yaw], at: SIM_TIME_S} replacing the "
                        "scenario's goals (robots start at their starts; one without tasks stays parked); the mission "
                        "ends when every task is done")
    p.add_argument("--serve", action="store_true",
                   help="keep the graph serving goals (/<robot>/navigate_to_pose, /<robot>/goal_pose) after the "
                        "mission, in the same pacing, until Ctrl-C; the results then cover the whole run")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: pick a free one)")
    p.add_argument("--timeout", type=float, default=300.0,
                   help="wall-clock limit of the whole run [s] (default 300)")
    p.add_argument("--grace", type=float, default=5.0,
                   help="when only robots whose controller died are left, wait this long [s] for a replacement "
                        "controller to take over before ending (default 5)")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--seed", type=int, default=0, help="planner seed, >= 0 (default 0)")
    p.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="tracking controller of every robot (default: config/controller.yaml, mernn)")
    p.add_argument("--model", type=Path, default=None,
                   help="MERNN model file for every controller (default: the shipped model)")
    p.add_argument("--disturbances", type=Path, default=None, metavar="FILE",
                   help="YAML file holding a 'disturbances:' section (config/disturbances/*.yaml); it replaces the "
                        "scenario's, and the scenario actually run is written to OUT/scenario.yaml")
    p.add_argument("--pause-at", type=float, default=None, metavar="S",
                   help="pause simulated time once at S seconds until /mrnav/sim/start is called again "
                        "(to inject a fault or inspect the graph at a known step)")
    p.add_argument("--quiet", action="store_true", help="no waiting nor progress lines: the first line, the start line and the summary")
    p.add_argument("--no-bag", action="store_true", help="do not record the run's topics into DIR/bag/ (rosbag2)")
    p.add_argument("--overwrite", action="store_true",
                   help="reuse an --out folder that holds a run: its run files are deleted first")
    p.add_argument("--compose", choices=COMPOSE_MODES, default=DEFAULT_COMPOSE,
                   help="node processes: 'none' one per node, 'controllers' every controller node in one process "
                        "on one executor, 'all' every node in one process (default: %(default)s, the fastest "
                        "measured)")
    p.add_argument("--only", default=",".join(PARTS), metavar="PARTS",
                   help="start only these parts of the graph here, comma-separated from planner,sim,controllers "
                        "(the rest runs on another host on the same --domain-id; default: all)")
    p.add_argument("--robots", default=None, metavar="NAMES",
                   help="start the controllers of these robots only, comma-separated (default: every robot)")
    p.add_argument("--discovery", choices=("localhost", "subnet"), default=None,
                   help="DDS discovery range (ROS_AUTOMATIC_DISCOVERY_RANGE): 'localhost' keeps the graph on "
                        "this host, 'subnet' finds nodes on other hosts (default: $ROS_AUTOMATIC_DISCOVERY_RANGE, "
                        "else localhost); ROS_STATIC_PEERS from the environment is honoured")
    args = p.parse_args(argv)
    resolve_scenario(p, args)
    parts = [x.strip() for x in args.only.split(",") if x.strip()]
    bad = [x for x in parts if x not in PARTS]
    if bad or not parts:
        p.error(f"--only {args.only!r}: comma-separated parts from {', '.join(PARTS)}")
    args.only = tuple(x for x in PARTS if x in parts)
    if args.robots is not None:
        args.robots = tuple(x.strip() for x in args.robots.split(",") if x.strip())
        if not args.robots:
            p.error("--robots: give at least one robot name")
        twice = sorted({r for r in args.robots if args.robots.count(r) > 1})
        if twice:
            p.error(f"--robots: {', '.join(twice)} named more than once")
        if "controllers" not in args.only:
            p.error("--robots selects controllers: --only must include 'controllers'")
        if args.only == PARTS:
            p.error("--robots starts some robots' controllers for a graph split over hosts: give --only too "
                    "(e.g. --only controllers --robots ... here, the rest on the other host)")
    if args.only != PARTS and args.domain_id is None:
        p.error("--only starts part of a graph: give the same --domain-id N on every host")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        p.error("--domain-id must be in 0..232")
    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        p.error("--timeout must be > 0")
    if not (args.grace >= 0 and math.isfinite(args.grace)):
        p.error("--grace must be >= 0")
    if args.pause_at is not None and not (args.pause_at > 0 and math.isfinite(args.pause_at)):
        p.error("--pause-at must be > 0")
    if args.seed < 0:
        p.error("--seed must be >= 0")
    if args.hold and getattr(args, "serve", False):
        p.error("--hold and --serve both keep the graph after the mission: give one (--serve serves goals, its robots "
                "parked between them; --hold keeps the robots parked and serves none)")
    if args.model is not None:
        if not args.model.is_file():
            p.error(f"--model {args.model}: file not found")
        args.model = args.model.resolve()
    return args


def _default_out(scenario_name: str) -> Path:
    """``runs/<date>-<time>-<scenario>`` (:func:`mrnav_sim.launch.output_dir.default_run_folder`: the name made a plain
    folder name, a long one cut), with ``-2``, ``-3``... when two runs start in the same second."""
    from mrnav_sim.launch.output_dir import default_run_folder

    return default_run_folder(scenario_name)


class _Stop:
    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum, _frame) -> None:
        self.requested = True


def _with_disturbances(scenario, section, out: Path):
    """The scenario with the ``disturbances`` ``section`` (of ``--disturbances FILE``), written to ``out/scenario.yaml``."""
    from mrnav_sim.model.scenario import load_scenario, with_map_in
    from mrnav_sim.model.yaml_file import dump_yaml

    out.mkdir(parents=True, exist_ok=True)
    doc = with_map_in(scenario, out)  # its map copied beside it: the copy in out/ needs nothing from outside
    doc["disturbances"] = section.as_dict()
    merged = (out / "scenario.yaml").resolve()
    merged.write_text(dump_yaml(doc, sort_keys=False), encoding="utf-8")
    return load_scenario(merged), merged


def _inputs(scenario, scenario_path: Path, args) -> list[Path]:
    """The files a run reads (its scenario and map, ``--tasks``, ``--disturbances``): ``--overwrite`` keeps them
    when they lie in the run folder (a run's ``scenario.yaml`` run again into its own folder)."""
    from mrnav_sim.model.occupancy_map import map_files

    files = [scenario_path, getattr(args, "tasks", None), args.disturbances]
    return files + (list(map_files(scenario.map_file)) if scenario.map_file is not None else [])


def _record_scenario(scenario, out: Path) -> None:
    """Write the scenario run to ``out/scenario.yaml`` (its map, if any, copied beside it), so that a run folder,
    with or without its bag, says what was run."""
    from mrnav_sim.model.scenario import with_map_in
    from mrnav_sim.model.yaml_file import dump_yaml

    doc = with_map_in(scenario, out)
    (out / "scenario.yaml").write_text(dump_yaml(doc, sort_keys=False), encoding="utf-8")


def _with_tasks(scenario, out: Path):
    """(The parked scenario of a ``--tasks`` run, written to ``out/scenario.yaml``, its path)."""
    from mrnav_sim.launch.task_list import parked_scenario
    from mrnav_sim.model.scenario import load_scenario
    from mrnav_sim.model.yaml_file import dump_yaml

    out.mkdir(parents=True, exist_ok=True)
    parked = (out / "scenario.yaml").resolve()
    parked.write_text(dump_yaml(parked_scenario(scenario, out), sort_keys=False), encoding="utf-8")
    return load_scenario(parked), parked


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    from mrnav_sim.model.scenario import ScenarioError, load_scenario

    if not (config_dir() / "sim.yaml").is_file():  # the nodes' parameter files (and the default scenario) live there
        where = "$MRNAV_CONFIG" if "MRNAV_CONFIG" in os.environ else "the repository's config/"
        print(f"bringup: no mrnav config folder at {config_dir()} ({where}): this mrnav_sim runs away from its "
              "repository (a colcon install); set MRNAV_CONFIG to the repository's config/ folder", file=sys.stderr)
        return 2

    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    if args.model and args.controller and args.controller != "mernn":  # as track says it
        print(f"bringup: warning: --model is the MERNN's: not used with --controller {args.controller}", file=sys.stderr)
    unknown = [r for r in (args.robots or ()) if r not in scenario.robot_names]
    if unknown:
        print(f"bringup: --robots: {', '.join(unknown)} not in scenario {scenario.name!r} "
              f"(robots: {', '.join(scenario.robot_names)})", file=sys.stderr)
        return 2
    section = tasks = None  # every input checked before the run folder is made: a refused run leaves none
    if args.disturbances is not None:
        from mrnav_sim.sim.disturbances import load_disturbances

        try:
            section = load_disturbances(str(args.disturbances))
        except (ValueError, OSError) as exc:
            print(f"bringup: {exc}", file=sys.stderr)
            return 2
    if getattr(args, "tasks", None) is not None:
        from mrnav_sim.launch.task_list import load_tasks

        try:
            tasks = load_tasks(args.tasks, scenario)
        except ValueError as exc:
            print(f"bringup: {exc}", file=sys.stderr)
            return 2
    from mrnav_sim.launch.output_dir import OutputError, prepare_output_dir

    out = Path(args.out or _default_out(scenario.name))
    made = not os.path.exists(out)  # (os.path: a name too long is no traceback on Python 3.11)
    new_folders = [q for q in (out, *out.parents) if not os.path.exists(q)]  # (removed again, empty, when refused)
    scenario_path = Path(args.scenario).resolve()
    if (section is not None or tasks is not None) and (out / "scenario.yaml").resolve() == scenario_path:
        flag = "--disturbances" if section is not None else "--tasks"
        print(f"bringup: --out {out} holds the scenario this run reads ({out / 'scenario.yaml'}), and with {flag} the "
              f"run writes its own scenario there; choose another --out", file=sys.stderr)
        return 2
    try:
        prepare_output_dir(out, overwrite=args.overwrite, keep=_inputs(scenario, scenario_path, args),
                           what="--out" if args.out else "the run folder")
    except OutputError as exc:
        for q in new_folders:  # deepest first: no empty runs/ is left behind
            if os.path.isdir(q) and not any(q.iterdir()):
                q.rmdir()
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    from mrnav_sim.launch.mission import Mission

    try:
        if section is not None:
            scenario, scenario_path = _with_disturbances(scenario, section, out)
        if tasks is not None:
            scenario, scenario_path = _with_tasks(scenario, out)
        if section is None and tasks is None and (out / "scenario.yaml").resolve() != scenario_path:
            _record_scenario(scenario, out)  # the run's record: its scenario (the nodes read the file given)
    except (ValueError, OSError) as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    before = {p.name for p in out.iterdir()}  # what the launcher wrote before the mission (the scenario, its map)
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        mission = Mission(scenario, scenario_path, out, config_dir(), args, stop, tasks=tasks)
        return mission.run()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        if made and out.is_dir() and {p.name for p in out.iterdir()} <= before:
            shutil.rmtree(out)  # refused before it started (e.g. a held domain): no empty run folder is left


def cli() -> None:
    """The command (``python -m mrnav_sim.bringup``, ``mrnav-bringup``): :func:`main`, then the process ends with its
    exit code as soon as its output is flushed, without the interpreter's finalization (see
    :mod:`mrnav_sim.launch.exit_guard`: after the report, nothing of the middleware's teardown can hold it)."""
    from mrnav_sim.launch.exit_guard import leave

    leave(main())


if __name__ == "__main__":
    cli()
