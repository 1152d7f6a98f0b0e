"""Benchmark of the whole graph: wall time, real-time factor, per-step round trip and memory.

Runs ``python -m mrnav_sim.bringup`` (lockstep, no figures) on the paper
mission and on generated open maps with 10 and 20 robots, and times the whole
``make run`` path (bringup with figures) on the paper mission; each case with
rclpy's EventsExecutor (mrnav's default) and, side by side, the classic
SingleThreadedExecutor. Prints a Markdown table. Usage: ``.venv/bin/python bench/graph.py [--robots 10 20] [--repeat 1]``

Disturbance table: the paper mission and the crossing scenario (or the
scenarios given with ``--disturbance-scenarios``) under a disturbance profile
(``--disturbances FILE``, default ``config/disturbances/realistic.yaml``,
through ``bringup --disturbances``), with the shipped MERNN, the
clean-trained MERNN and Kanayama: goals reached, contacts, minimum separation
and clearance, largest true-pose tracking error. ``--only-disturbances`` runs
just that table (the fleet check: any scenario, e.g. the fleet issue's, can
be given); ``--no-disturbances`` skips it.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def run_bringup(scenario: Path, out: Path, plots: bool, executor: str, extra: tuple[str, ...] = ()) -> dict:
    """One ``python -m mrnav_sim.bringup`` run; ``executor`` is every node's rclpy executor (MRNAV_EXECUTOR)."""
    cmd = [sys.executable, "-m", "mrnav_sim.bringup", "--scenario", str(scenario), "--out", str(out), "--quiet",
           *extra]
    if not plots:
        cmd.append("--no-plots")
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, env={**os.environ, "MRNAV_EXECUTOR": executor})
    total = time.perf_counter() - t0
    metrics_path = out / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    steps = round(metrics.get("sim_time_s", 0.0) / 0.1)
    wall = metrics.get("wall_time_s") or float("nan")
    return {"code": proc.returncode, "total_s": total, "sim_s": metrics.get("sim_time_s", float("nan")),
            "mission_wall_s": wall, "rtf": metrics.get("real_time_factor") or float("nan"),
            "round_trip_ms": 1000.0 * wall / steps if steps else float("nan"),
            "rss_mb": sum((metrics.get("node_peak_rss_mb") or {}).values()),
            "reached": metrics.get("all_reached"), "tail": proc.stdout[-600:] + proc.stderr[-600:],
            "metrics": metrics}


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
    ap.add_argument("--robots", type=int, nargs="*", default=[10, 20])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--executors", nargs="*", default=["events", "single_threaded"],
                    help="rclpy executors to compare side by side (MRNAV_EXECUTOR of every node)")
    ap.add_argument("--disturbances", type=Path, default=REPO / "config/disturbances/realistic.yaml",
                    help="disturbance profile of the disturbance table (a file with a 'disturbances:' section)")
    ap.add_argument("--disturbance-scenarios", type=Path, nargs="*",
                    default=[REPO / "config/paper_three_robots.yaml", REPO / "config/crossing_four_robots.yaml"])
    ap.add_argument("--no-disturbances", action="store_true", help="skip the disturbance table")
    ap.add_argument("--only-disturbances", action="store_true", help="run only the disturbance table")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="mrnav-bench-") as tmp:
        tmp = Path(tmp)
        dist_lines = [] if args.no_disturbances else disturbance_table(
            [p.resolve() for p in args.disturbance_scenarios], args.disturbances.resolve(), tmp)
        if args.only_disturbances:
            print("\n".join(dist_lines))
            return 0
        cases = [("paper mission (3 robots), figures: the `make run` job", REPO / "config/paper_three_robots.yaml",
                  True),
                 ("paper mission (3 robots), no figures", REPO / "config/paper_three_robots.yaml", False)]
        for n in args.robots:
            path = tmp / f"open{n}.yaml"
            path.write_text(yaml.safe_dump(open_map(n, seed=n)))
            cases.append((f"open map, {n} robots, no figures", path, False))
        for label, scenario, plots in cases:
            for executor in args.executors:
                for rep in range(args.repeat):
                    res = run_bringup(scenario, tmp / f"run-{len(rows)}", plots, executor)
                    res["executor"] = executor
                    rows.append((label, res))
                    print(f"... {label}, {executor}: exit {res['code']}, {res['total_s']:.1f} s", file=sys.stderr,
                          flush=True)
                if res["code"] != 0:
                    print(res["tail"], file=sys.stderr)
    print(f"\nmachine: {os.cpu_count()} cores, Python {platform.python_version()}, {platform.machine()}\n")
    print("| case | executor | exit | whole command [s] | simulated [s] | mission wall [s] | real-time factor | "
          "round trip per step [ms] | peak RSS of the graph [MiB] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for label, r in rows:
        print(f"| {label} | {r['executor']} | {r['code']} | {r['total_s']:.1f} | {r['sim_s']:.1f} | {r['mission_wall_s']:.2f} | "
              f"{r['rtf']:.1f} | {r['round_trip_ms']:.2f} | {r['rss_mb']:.0f} |")
    print("\n".join(dist_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
