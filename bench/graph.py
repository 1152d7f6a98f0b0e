"""Benchmark of the whole graph: wall time, real-time factor, per-step round trip, memory and CPU.

Two tables, each comparing its candidates side by side in one run on the same inputs:

1. *Executors* (``--executors``): ``python -m mrnav_sim.bringup`` (lockstep, no
   figures) on the paper mission and on generated open maps with ``--robots``
   robots, and the whole ``make run`` path (with figures) on the paper mission,
   with rclpy's EventsExecutor (mrnav's default) and the classic SingleThreadedExecutor,
   each with the rosbag2 recording of every topic (the default) and without (``--no-bag``,
   ``--recording``), to show what recording costs.
2. *Composition* (``--modes``): the paper mission and generated grid maps with
   ``--grid`` robots (10 columns, 2.3 m apart, each robot 1.7 m from its goal,
   no crossings) in every ``--compose`` mode: time to the start (process start,
   DDS discovery, planning, readiness handshake), mission wall time, real-time
   factor, round trip per step, peak memory of the whole graph (sum of every
   node process's VmHWM) and CPU seconds of the launcher and all its nodes,
   each without and with the rosbag2 recording (``--mode-recording``).
   ``all-dds`` is ``all`` with the in-process hand-off turned off
   (``MRNAV_LOCAL_DELIVERY=0``: every message through DDS, as before it); ``all-bag-each`` and
   ``controllers-bag-each`` are those modes with the bag recorder subscribing every per-robot topic
   (``MRNAV_BAG_BATCHES=0``, as before it took the containers' batches; the same as their mode without the bag).
   ``none`` with more than ``--none-max`` (20) robots is left out by default: one process per node,
   50 robots are 53 processes (about 4.7 GB), 100 are 102 (about 8.7 GB), more than a shared 2-core machine
   gives one session; ``--none-max 100`` runs them (50 start and complete since the launcher widened
   LOCALHOST discovery, see ``mrnav_sim.ros.discovery_profile``; 100 did not become ready on 2 shared
   cores: docs/benchmarks/graph.md, "none at 50 and 100 robots"); ``--two-hosts`` adds the paper
   mission split over two launchers, on this host's loopback and over two network
   namespaces (root only), with and without the step bridge (``--bridge``), and with the launchers
   taking the step records in batches (the default of a split graph without a bag) or one by one
   (``--records batched each``: ``MRNAV_STEP_RECORDS=each``); the two-namespace rows run twice, sharing the
   machine's CPUs and with each namespace on half of them (``--own-cores no yes``: "a core each" on 2 cores, as
   two machines have their own); with the bag, the split rows record it on the simulator's side (``--split-bag
   sim``: one bag of the whole run, as one host records) and/or on both sides (``both``). "Whole command" is launch to exit
   (for the split: both launchers, the namespaces made and removed included), beside the mission wall.

Usage: ``.venv/bin/python bench/graph.py [--robots 10 20] [--executors events] [--grid 20 50 100]
[--modes none controllers all-dds all] [--mode-recording no-bag bag] [--none-max 20] [--timeout 300] [--repeat 1]
[--recording bag no-bag] [--two-hosts auto|yes|no] [--bridge on off] [--records batched each] [--own-cores no yes]
[--split-bag sim both]``

Disturbance table: the paper mission and the crossing scenario (or the
scenarios given with ``--disturbance-scenarios``) under a disturbance profile
(``--disturbances FILE``, default ``config/disturbances/realistic.yaml``,
through ``bringup --disturbances``), with the shipped MERNN, the
clean-trained MERNN (both behind the actuator predictor of the profile's lag and
latency, the controller node's default ``actuator_predictor: true``) and Kanayama (as
published): goals reached, contacts, minimum separation
and clearance, largest true-pose tracking error. ``--only-disturbances`` runs
just that table (the fleet check: any scenario, e.g. the fleet issue's, can
be given); ``--no-disturbances`` skips it.

Live-fleet table (:mod:`live_goals`, ``--live 3 10 25``, ``--only-live``): goal-to-new-plan latency on a
served fleet of the open map (action goal accepted to ``/<robot>/plan`` received) and a task-list run of
10 robots x 5 tasks with its wall time and real-time factor.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]


def open_map(n: int, seed: int) -> dict:
    """An open workspace with ``n`` robots crossing it in lanes, a few small obstacles between the lanes."""
    rng = np.random.default_rng(seed)
    spacing = 0.8
    height = spacing * (n + 1)
    width = max(8.0, 0.6 * height)
    robots = []
    ys = spacing * (np.arange(n) + 1)
    goals = ys.copy()
    # Swap some neighbouring goals so that paths cross and the planner must coordinate them.
    for i in range(0, n - 1, 4):
        goals[i], goals[i + 1] = goals[i + 1], goals[i]
    for i in range(n):
        robots.append({"name": f"r{i:02d}", "start": [1.0, float(ys[i])], "goal": [width - 1.0, float(goals[i])]})
    obstacles = []
    for _ in range(max(2, n // 4)):
        x = float(rng.uniform(3.0, width - 3.0))
        y = float(spacing * (rng.integers(1, n) + 0.5))
        obstacles.append({"type": "circle", "center": [x, y], "radius": 0.15})
    return {"name": f"open-{n}-robots", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": width, "ymax": height},
            "sample_time": 0.1, "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2,
                                          "max_wheel_speed": 1.0},
            "clearance": 0.05, "nominal_speed": 0.3, "obstacles": obstacles, "robots": robots}


def grid_map(n: int) -> dict:
    """An open workspace with ``n`` robots on a grid 2.3 m apart (10 columns), each 1.7 m left of its goal.

    For 100 robots this is the 23 m map of issue 12: no paths cross, so planning is quick and the mission
    measures the graph, not the planner.
    """
    cols, pitch = min(n, 10), 2.3
    rows = (n + cols - 1) // cols
    robots = [{"name": f"r{i:03d}", "start": [0.3 + pitch * (i % cols), 1.15 + pitch * (i // cols)],
               "goal": [2.0 + pitch * (i % cols), 1.15 + pitch * (i // cols)]} for i in range(n)]
    return {"name": f"grid-{n}-robots", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": pitch * cols,
                                                      "ymax": pitch * rows},
            "sample_time": 0.1, "robot": {"radius": 0.15, "wheel_radius": 0.075, "wheel_base": 0.2,
                                          "max_wheel_speed": 1.0},
            "clearance": 0.05, "nominal_speed": 0.3, "obstacles": [], "robots": robots}


def _children_cpu_s() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def _result(code: int, total: float, cpu: float, out: Path, stdout: str) -> dict:
    metrics_path = out / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    steps = round(metrics.get("sim_time_s", 0.0) / 0.1)
    wall = metrics.get("wall_time_s") or float("nan")
    ready = re.search(r"ready after ([0-9.]+) s", stdout) or re.search(r"started by the simulator's host after "
                                                                          r"([0-9.]+) s", stdout)
    return {"code": code, "total_s": total, "sim_s": metrics.get("sim_time_s", float("nan")),
            "mission_wall_s": wall, "rtf": metrics.get("real_time_factor") or float("nan"),
            "round_trip_ms": 1000.0 * wall / steps if steps else float("nan"),
            "rss_mb": sum((metrics.get("node_peak_rss_mb") or {}).values()),
            "node_cpu_s": sum((metrics.get("node_cpu_s") or {}).values()), "cpu_s": cpu,
            "ready_s": float(ready.group(1)) if ready else float("nan"),
            "reached": metrics.get("all_reached"), "tail": stdout[-900:], "metrics": metrics,
            "bag_mib": sum(f.stat().st_size for f in (out / "bag").glob("*")) / 2**20 if (out / "bag").exists() else 0.0}


def run_bringup(scenario: Path, out: Path, plots: bool, executor: str, extra: tuple = (),
                timeout: float = 300.0, bag: bool = True, env: Optional[dict] = None) -> dict:
    """One ``python -m mrnav_sim.bringup`` run; ``executor`` is every node's rclpy executor (MRNAV_EXECUTOR),
    ``env`` more environment variables."""
    cmd = [sys.executable, "-m", "mrnav_sim.bringup", "--scenario", str(scenario), "--out", str(out), "--quiet",
           "--timeout", str(timeout), *extra]
    if not plots:
        cmd.append("--no-plots")
    if not bag:
        cmd.append("--no-bag")
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env={**os.environ, "MRNAV_EXECUTOR": executor, **(env or {})})
    total = time.perf_counter() - t0
    return _result(proc.returncode, total, _children_cpu_s() - cpu0, out, proc.stdout + proc.stderr)


class _SameHost:
    """Stands in for :class:`mrnav_sim.launch.netns.TwoHosts` to run both sides on this host (loopback)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None

    @staticmethod
    def command(side: str, cmd: list[str]) -> list[str]:
        return cmd


def run_two_hosts(scenario: Path, out: Path, timeout: float, namespaces: bool = True,
                  bag: tuple[bool, bool] = (True, True), bridge: bool = True, records: str = "batched",
                  own_cores: bool = False) -> dict:
    """The mission split over two launchers: planner and simulator in one, controllers in the other.

    ``namespaces``: each in its own network namespace (veth pair, discovery over the subnet), else both on this
    host's loopback; ``bag``: whether each side (planner+sim, controllers) records its rosbag2; ``bridge``: the
    step bridge batches the per-step messages between the two (the default; off: ``MRNAV_STEP_BRIDGE=0``,
    one DDS message per robot and step each way); ``records``: how the launchers take the step records
    (``batched``, the default, or ``each``: ``MRNAV_STEP_RECORDS``; only without the bag); ``own_cores``: each
    namespace on half of the machine's CPUs (:func:`mrnav_sim.launch.netns.core_split`), as two machines.
    """
    from mrnav_sim.ros.domain import pick_domain_id, release_domain_id
    from mrnav_sim.launch.netns import TwoHosts

    domain = pick_domain_id()
    base = [sys.executable, "-m", "mrnav_sim.bringup", "--scenario", str(scenario), "--quiet", "--no-plots",
            "--timeout", str(timeout), "--domain-id", str(domain), "--discovery",
            "subnet" if namespaces else "localhost"]
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    env["MRNAV_STEP_BRIDGE"] = "1" if bridge else "0"
    env["MRNAV_STEP_RECORDS"] = records
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    with (TwoHosts(own_cores=own_cores) if namespaces else _SameHost()) as hosts:
        procs = {side: subprocess.Popen(hosts.command(side, [*base, "--out", str(out / side), "--only", only,
                                                             *(() if record else ("--no-bag",))]),
                                        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                        text=True)
                 for (side, only), record in zip((("a", "planner,sim"), ("b", "controllers")), bag)}
        outputs = {side: p.communicate()[0] for side, p in procs.items()}
    total = time.perf_counter() - t0
    release_domain_id(domain)  # (each run takes a fresh one: this process never picks one it holds)
    res = _result(max(p.returncode for p in procs.values()), total, _children_cpu_s() - cpu0, out / "a",
                  outputs["a"])
    res["rss_mb"] += sum((json.loads((out / "b" / "metrics.json").read_text()).get("node_peak_rss_mb") or {})
                         .values()) if (out / "b" / "metrics.json").exists() else float("nan")
    return res


MODE_VARIANTS = {"all-dds": ("all", {"MRNAV_LOCAL_DELIVERY": "0"}),
                 "all-bag-each": ("all", {"MRNAV_BAG_BATCHES": "0"}),
                 "controllers-bag-each": ("controllers", {"MRNAV_BAG_BATCHES": "0"})}
"""Benchmark modes that are a --compose mode with other settings: (mode, environment)."""
from mrnav_sim.launch.graph_layout import COMPOSE_MODES as LAUNCHER_MODES  # noqa: E402

COMPOSE_MODES = (*LAUNCHER_MODES, *MODE_VARIANTS)
"""What --modes takes: the launcher's --compose modes and the variants above."""


DISTURBED_CONTROLLERS = {
    "MERNN default (domain-randomised)": (),
    "MERNN clean-trained": ("--model", str(REPO / "src/mrnav_controller/models/mernn_clean.json")),
    "kanayama": ("--controller", "kanayama"),
}


def position_error(csv_path: Path) -> float:
    """Largest distance [m] between the true pose and the reference in a run's ``<robot>.csv``."""
    if not csv_path.exists():
        return float("nan")
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    dist = np.hypot(data["ex_map"], data["ey_map"])
    return float(np.nanmax(dist)) if np.any(np.isfinite(dist)) else float("nan")


def disturbance_table(scenarios: list[Path], profile: Path, tmp: Path) -> list[str]:
    """Markdown lines: each scenario x controller under the disturbance profile, safety and tracking figures."""
    lines = [f"\nDisturbances from {profile.relative_to(REPO) if profile.is_relative_to(REPO) else profile}:\n",
             "| scenario | controller | exit | all reached | contacts | min separation [m] | planned minimum [m] | "
             "min clearance [m] | max true-pose position error [cm] | max final error [cm] | max odometry drift [cm] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    margins = []
    for scenario in scenarios:
        doc = yaml.safe_load(scenario.read_text())
        robot = doc.get("robot") or {}
        planned = 2 * robot.get("radius", 0.15) + doc.get("clearance", 0.05)
        for cname, extra in DISTURBED_CONTROLLERS.items():
            run_dir = tmp / f"dist-{scenario.stem}-{len(lines)}"
            res = run_bringup(scenario, run_dir, False, "events", ("--disturbances", str(profile), *extra))
            m = res["metrics"]
            robots = m.get("robots", [])

            def worst(key):
                vals = [r[key] for r in robots if r.get(key) is not None]
                return 100 * max(vals) if vals else float("nan")

            err = max((position_error(run_dir / f"{r['name']}.csv") for r in robots), default=float("nan"))
            sep = m.get("min_robot_separation_m")
            clear = m.get("min_obstacle_clearance_m")
            lines.append(f"| {doc.get('name')} | {cname} | {res['code']} | {m.get('all_reached')} | "
                         f"{len(m.get('collisions', []))} | {'-' if sep is None else f'{sep:.3f}'} | {planned:.3f} | "
                         f"{'-' if clear is None else f'{clear:.3f}'} | {100 * err:.2f} | "
                         f"{worst('final_position_error_m'):.2f} | {worst('max_odom_drift_m'):.2f} |")
            print(f"... disturbed {doc.get('name')}, {cname}: exit {res['code']}", file=sys.stderr, flush=True)
            if res["code"] != 0:
                print(res["tail"], file=sys.stderr)
            margins.append((doc.get("name"), cname, err, doc.get("clearance", 0.05)))
    lines += ["", "Margins: a robot keeps radius + clearance from obstacles and walls, two robots keep 2 radius + "
              "clearance, at the same time, on their plans; tracking errors e eat into them, one error against an "
              "obstacle and up to two (one per robot) between robots, so a contact needs e > clearance (obstacle) or "
              "2 e > clearance (robots):", ""]
    for name, cname, err, clearance in margins:
        lines.append(f"- {name}, {cname}: largest tracking error {100 * err:.2f} cm: clearance needed "
                     f"{100 * err:.2f} cm (obstacles), {200 * err:.2f} cm (robots), the scenario's clearance "
                     f"{100 * clearance:.1f} cm: {'enough' if 2 * err < clearance else 'NOT enough'}")
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="*", default=[10, 20],
                    help="robot counts of the executor comparison (the first table), default 10 20")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs of each configuration, side by side in turn (the tables keep the median), default 1")
    ap.add_argument("--executors", nargs="*", default=["events", "single_threaded"],
                    help="rclpy executors to compare side by side (MRNAV_EXECUTOR of every node); the bare flag "
                         "(none): skip the executor table")
    ap.add_argument("--recording", nargs="*", default=["bag", "no-bag"], choices=["bag", "no-bag"],
                    help="with and/or without the rosbag2 recording, side by side")
    ap.add_argument("--grid", type=int, nargs="*", default=[20, 50, 100], help="robot counts of the grid maps")
    ap.add_argument("--modes", nargs="*", default=["none", "controllers", "all-dds", "all"],
                    help="--compose modes to compare (all-dds: all with MRNAV_LOCAL_DELIVERY=0, every message "
                         "through DDS, as before the in-process hand-off)")
    ap.add_argument("--mode-recording", nargs="*", default=["no-bag", "bag"], choices=["bag", "no-bag"],
                    help="the composition table with and/or without the rosbag2 recording")
    ap.add_argument("--none-max", type=int, default=20,
                    help="largest robot count run with --compose none (one process per node: 50 robots are 53 "
                         "processes and about 4.7 GB, 100 are 102 and about 8.7 GB, above the about 40 node processes "
                         "a shared 2-core machine allows one session; --none-max 100 where memory allows)")
    ap.add_argument("--timeout", type=float, default=300.0, help="bringup --timeout of each run [s]")
    ap.add_argument("--two-hosts", choices=("auto", "yes", "no"), default="auto",
                    help="add the paper mission over two network namespaces (auto: when they can be made)")
    ap.add_argument("--own-cores", nargs="*", choices=("yes", "no"), default=["no", "yes"],
                    help="the two-namespace rows with each namespace on its own half of the CPUs (yes: as two "
                         "machines) and/or sharing them (no)")
    ap.add_argument("--bridge", nargs="*", default=["on", "off"], choices=["on", "off"],
                    help="the two-host runs with and/or without the step bridge (per-step messages batched)")
    ap.add_argument("--split-bag", nargs="*", default=["sim"], choices=["sim", "both"],
                    help="split rows with the bag: recorded on the simulator's side only (sim: one bag of the whole "
                         "run, as one host records; the controllers' launcher with --no-bag) and/or by both "
                         "launchers (both: each records the whole graph, every per-robot message crossing to the "
                         "other side's recorder too)")
    ap.add_argument("--records", nargs="*", default=["batched"], choices=["batched", "each"],
                    help="split rows: the launchers take the step records in batches and/or one by one (without the bag)")
    ap.add_argument("--disturbances", type=Path, default=REPO / "config/disturbances/realistic.yaml",
                    help="disturbance profile of the disturbance table (a file with a 'disturbances:' section)")
    ap.add_argument("--disturbance-scenarios", type=Path, nargs="*",
                    default=[REPO / "config/paper_three_robots.yaml", REPO / "config/crossing_four_robots.yaml"],
                    help="scenarios of the disturbance table (default the paper mission and the crossing robots)")
    ap.add_argument("--no-disturbances", action="store_true", help="skip the disturbance table")
    ap.add_argument("--only-disturbances", action="store_true", help="run only the disturbance table")
    ap.add_argument("--live", type=int, nargs="*", default=[3, 10, 25],
                    help="robot counts of the live-fleet latency table (goal accepted to new plan); the bare flag "
                         "(no count): skip it")
    ap.add_argument("--only-live", action="store_true", help="run only the live-fleet table (latency, task list)")
    ap.add_argument("--write-grid", nargs=2, metavar=("N", "FILE"),
                    help="only write the grid map of N robots as a scenario to FILE (for bringup), and exit")
    args = ap.parse_args()
    if args.write_grid:
        from bench_args import writable_file

        n, out = args.write_grid
        problem = None if n.isdigit() and int(n) >= 1 else f"--write-grid: {n!r} robots (a count >= 1)"
        problem = problem or writable_file("--write-grid", out)
        if problem:
            ap.error(problem)
        Path(out).write_text(yaml.safe_dump(grid_map(int(n)), sort_keys=False), encoding="utf-8")
        print(f"wrote {out} (grid map, {n} robots)")
        return 0
    problems = [f"--modes: {m!r} is none of {', '.join(COMPOSE_MODES)}" for m in args.modes if m not in COMPOSE_MODES]
    problems += [f"--{name}: {v} robots (at least 1)" for name in ("robots", "grid", "live")
                 for v in getattr(args, name) or [] if v < 1]
    problems += [f"--{name} must be at least 1, got {getattr(args, name)}" for name in ("repeat", "none_max")
                 if getattr(args, name) < 1]
    if args.timeout <= 0:
        problems.append(f"--timeout must be > 0 s, got {args.timeout:g}")
    if problems:  # before anything runs (a typo in --modes ran every case, to fail each)
        print("\n".join(f"error: {p}" for p in problems), file=sys.stderr)
        return 2
    if not args.no_disturbances:  # the table's inputs, checked before anything runs
        from mrnav_sim.model.scenario import ScenarioError, load_scenario
        from mrnav_sim.sim.disturbances import load_disturbances

        problems = []
        try:
            load_disturbances(str(args.disturbances))
        except ValueError as exc:
            problems.append(str(exc))
        for path in args.disturbance_scenarios:
            try:
                load_scenario(path)
            except ScenarioError as exc:
                problems.append(str(exc))
        if problems:
            print("\n".join(f"error: {p}" for p in problems), file=sys.stderr)
            return 2
    paper = REPO / "config/paper_three_robots.yaml"
    rows = []
    modes_rows = []
    with tempfile.TemporaryDirectory(prefix="mrnav-bench-") as tmp:
        tmp = Path(tmp)
        if (args.live or args.only_live) and not args.only_disturbances:
            from live_goals import live_table

            live_lines = live_table(open_map, args.live, tmp)
            if args.only_live:
                print(f"\nmachine: {os.cpu_count()} cores, load average at the end {os.getloadavg()[0]:.1f}\n")
                print("\n".join(live_lines))
                return 0
        else:
            live_lines = []
        dist_lines = [] if args.no_disturbances else disturbance_table(
            [p.resolve() for p in args.disturbance_scenarios], args.disturbances.resolve(), tmp)
        if args.only_disturbances:
            print("\n".join(dist_lines))
            return 0
        cases = [("paper mission (3 robots), figures: the `make run` job", paper, True),
                 ("paper mission (3 robots), no figures", paper, False)] if args.executors else []
        for n in args.robots if args.executors else []:
            path = tmp / f"open{n}.yaml"
            path.write_text(yaml.safe_dump(open_map(n, seed=n)))
            cases.append((f"open map, {n} robots, no figures", path, False))
        for label, scenario, plots in cases:
            for executor in args.executors:
                for recording in args.recording:
                    for rep in range(args.repeat):
                        res = run_bringup(scenario, tmp / f"run-{len(rows)}", plots, executor, ("--compose", "none"),
                                          bag=recording == "bag")
                        res["executor"], res["recording"] = executor, recording
                        rows.append((label, res))
                        print(f"... {label}, {executor}, {recording}: exit {res['code']}, {res['total_s']:.1f} s",
                              file=sys.stderr, flush=True)
                if res["code"] != 0:
                    print(res["tail"], file=sys.stderr)
        grid = [("paper mission (3 robots)", 3, paper)]
        for n in args.grid:
            path = tmp / f"grid{n}.yaml"
            path.write_text(yaml.safe_dump(grid_map(n)))
            grid.append((f"grid map, {n} robots", n, path))
        for label, n, scenario in grid:
            # Repeats outermost: each mode's runs spread over the same minutes (the load of a shared machine drifts).
            for rep, mode in ((rep, mode) for rep in range(args.repeat) for mode in args.modes):
                if mode == "none" and n > args.none_max:
                    continue
                compose, env = MODE_VARIANTS.get(mode, (mode, {}))
                for recording in args.mode_recording:
                    res = run_bringup(scenario, tmp / f"mode-{len(modes_rows)}", False, "events",
                                      ("--compose", compose), args.timeout, bag=recording == "bag", env=env)
                    res["recording"] = recording
                    modes_rows.append((label, mode, res))
                    print(f"... {label}, --compose {mode}, {recording}: exit {res['code']}, {res['total_s']:.1f} s, "
                          f"load {os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)
                    if res["code"] != 0:
                        print(res["tail"], file=sys.stderr)
        from mrnav_sim.launch.netns import unavailable_reason

        reason = unavailable_reason()
        if args.two_hosts == "yes" or (args.two_hosts == "auto" and reason is None):
            # The same two launchers on this host's loopback and in two namespaces: what the split costs, and what
            # the namespaces (veth, subnet discovery) add to it.
            for rep in range(args.repeat):
                for recording in args.mode_recording:
                    # One host in the same minute as the split rows, which are read against it (the load of a
                    # shared machine changes from minute to minute), in an order rotated from repeat to repeat
                    # (what runs first in a minute may read slower).
                    variants = [("one host", None, "paper mission, one host (beside the split rows below)", None,
                                 None)]
                    variants += [(bridge, namespaces, label, records, bags) for bridge in args.bridge
                                 for namespaces, label in ((False, "paper mission, two launchers on one host "
                                                                   "(planner+sim / controllers, loopback)"),
                                                           (True, "paper mission, two namespaces (planner+sim / "
                                                                  "controllers)"),
                                                           *((("cores", "paper mission, two namespaces, a core each "
                                                                        "(planner+sim / controllers)"),)
                                                             if "yes" in args.own_cores else ()))
                                 if namespaces is not True or "no" in args.own_cores
                                 for records in (args.records if recording == "no-bag" else ["batched"])
                                 for bags in ((None,) if recording == "no-bag" else args.split_bag)]
                    shift = rep % len(variants)
                    for bridge, namespaces, label, records, bags in variants[shift:] + variants[:shift]:
                        if namespaces is None:
                            res = run_bringup(paper, tmp / f"one-host-{len(modes_rows)}", False, "events",
                                              ("--compose", "all"), args.timeout, bag=recording == "bag")
                            mode = "all"
                        else:
                            res = run_two_hosts(paper, tmp / f"two-hosts-{len(modes_rows)}", args.timeout,
                                                bool(namespaces), bag=(recording == "bag", bags == "both"),
                                                bridge=bridge == "on", records=records, own_cores=namespaces == "cores")
                            tag = f", records {records}" if len(args.records) > 1 and recording == "no-bag" else ""
                            tag += {"sim": ", bag on the simulator's side", "both": ", a bag on each side"}.get(bags, "")
                            mode = f"all, per host, bridge {bridge}{tag}"
                        res["recording"] = recording
                        modes_rows.append((label, mode, res))
                        print(f"... {label}, {recording}, {mode}: exit {res['code']}, {res['total_s']:.1f} s, "
                              f"mission {res['mission_wall_s']:.2f} s, load {os.getloadavg()[0]:.1f}",
                              file=sys.stderr, flush=True)
                        if res["code"] != 0:
                            print(res["tail"], file=sys.stderr)
        elif args.two_hosts == "auto":
            print(f"... two namespaces left out: {reason}", file=sys.stderr)
    print(f"\nmachine: {os.cpu_count()} cores, Python {platform.python_version()}, {platform.machine()}, "
          f"load average at the end {os.getloadavg()[0]:.1f}\n")
    if rows:
        print("| case | executor | bag | exit | whole command [s] | simulated [s] | mission wall [s] | real-time factor | "
              "round trip per step [ms] | peak RSS of the graph [MiB] | bag size [MiB] |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        for label, r in rows:
            print(f"| {label} | {r['executor']} | {'yes' if r['recording'] == 'bag' else 'no'} | {r['code']} | "
                  f"{r['total_s']:.1f} | {r['sim_s']:.1f} | {r['mission_wall_s']:.2f} | {r['rtf']:.1f} | "
                  f"{r['round_trip_ms']:.2f} | {r['rss_mb']:.0f} | {r['bag_mib']:.1f} |")
        print()
    if modes_rows:
        print("| case | --compose | bag | exit | whole command [s] | to the start [s] | simulated [s] | mission wall [s] | "
              "real-time factor | round trip per step [ms] | peak RSS of the graph [MiB] | CPU, all processes [s] |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for label, mode, r in modes_rows:
            print(f"| {label} | {mode} | {'yes' if r['recording'] == 'bag' else 'no'} | {r['code']} | {r['total_s']:.1f} | "
                  f"{r['ready_s']:.1f} | {r['sim_s']:.1f} | "
                  f"{r['mission_wall_s']:.2f} | {r['rtf']:.1f} | {r['round_trip_ms']:.2f} | {r['rss_mb']:.0f} | "
                  f"{r['cpu_s']:.1f} |")
        if args.repeat > 1:
            print("\n".join(median_lines(modes_rows)))
    print("\n".join(dist_lines))
    print("\n".join(live_lines))
    failed = [f"{label} ({res.get('executor') or res.get('recording')})" for label, res in rows if res["code"] != 0]
    failed += [f"{label}, {mode}, {res['recording']}" for label, mode, res in modes_rows if res["code"] != 0]
    if failed:  # figures of failed runs are no figures: say so in the exit status too
        print(f"\n{len(failed)} run(s) did not exit 0: " + "; ".join(failed), file=sys.stderr)
        return 1
    return 0


ONE_HOST = "paper mission, one host (beside the split rows below)"


def median_lines(modes_rows: list[tuple[str, str, dict]]) -> list[str]:
    """The repeats' medians per case, mode and bag, and the split rows against the one-host row of the same
    recording (mission wall and whole command; only completed runs count)."""
    groups: dict[tuple[str, str, str], list[dict]] = {}
    for label, mode, r in modes_rows:
        groups.setdefault((label, mode, r["recording"]), []).append(r)

    def median(key: tuple[str, str, str], field: str) -> float:
        values = [r[field] for r in groups.get(key, []) if r["code"] == 0]
        return float(np.median(values)) if values else float("nan")

    lines = ["", "Medians of the repeats (completed runs; split rows against the one-host row of the same recording):",
             "", "| case | --compose | bag | runs (completed) | mission wall [s] | real-time factor | "
                 "whole command [s] | mission wall against one host | whole command against one host |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (label, mode, recording), runs in groups.items():
        key, one = (label, mode, recording), (ONE_HOST, "all", recording)
        ratios = ("-", "-") if "per host" not in mode or one not in groups else tuple(
            f"{median(key, f) / median(one, f):.2f}x" for f in ("mission_wall_s", "total_s"))
        lines.append(f"| {label} | {mode} | {'yes' if recording == 'bag' else 'no'} | {len(runs)} "
                     f"({sum(r['code'] == 0 for r in runs)}) | {median(key, 'mission_wall_s'):.2f} | "
                     f"{median(key, 'rtf'):.1f} | {median(key, 'total_s'):.1f} | {ratios[0]} | {ratios[1]} |")
    return lines


if __name__ == "__main__":
    sys.exit(main())
