"""Long missions: is anything lost, or does a step get slower, past 2000 lockstep steps (the lanes' depth)?

The per-step lanes to the launcher (``/mrnav/fleet_step``, the batch topics ``/mrnav/bridge/*``) keep 2000 samples
(``topics.RECORD``); the paper mission is about 460 steps. This runs a long mission (default
``config/long_open_field.yaml``: three robots, 4264 steps at T = 0.1 s; ``--lanes N``: N robots on parallel 40 m
lanes, 2678 steps) in each ``--modes`` entry (``all``, ``none``: ``bringup --compose``; ``split``: ``--only
planner,sim`` and ``--only controllers`` on this host), with and without the bag (``--bag``), side by side on the
same scenario, and prints per run:

- the wall time per step in segments of ``--segment`` steps, from the launcher's progress lines (every run, the
  same measure with or without the bag);
- with the bag: per topic class (each robot's ``odom``, ``ground_truth``, ``wheel_cmd``, ``tracking_error``, and
  ``/clock``, ``/mrnav/fleet_step``) the steps of the mission missing from the bag and the duplicates (a step the
  simulator sent again because its answer was late), and the recorder's receive time per step by segment
  (``/mrnav/fleet_step``).

``--stall S`` stops the launcher that records (SIGSTOP) for S seconds once simulated time has passed ``--stall-at``
seconds, as a loaded machine does for shorter spells: what its bag then lacks is what the writers could not repair
from their histories.

Usage: ``.venv/bin/python bench/long_mission.py [--scenario FILE | --lanes N] [--modes all none split]
[--bag bag no-bag] [--stall 0] [--stall-at 100] [--segment 1000] [--timeout 900] [--keep]`` (the runs' folders
are removed at the end unless ``--keep``)
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
PROGRESS = re.compile(r"t =\s*([\d.]+) s\s+x\s*([\d.]+) real time")
CLASSES = ("odom", "ground_truth", "wheel_cmd", "tracking_error", "clock", "fleet_step")


def lanes_scenario(n: int) -> dict:
    """``n`` robots 0.5 m apart on parallel 40 m lanes of an open map (no crossings): 2678 steps at 0.15 m/s."""
    return {"name": f"long-lanes-{n}", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 42.0, "ymax": 0.5 * n + 1.0},
            "sample_time": 0.1, "nominal_speed": 0.15,
            "robots": [{"name": f"r{i + 1:03d}", "start": [1.0, 0.75 + 0.5 * i, 0.0], "goal": [41.0, 0.75 + 0.5 * i]}
                       for i in range(n)]}


class Launcher:
    """One ``bringup`` process; its output lines collected on a thread (progress: (sim t [s], wall [s]))."""

    def __init__(self, args: list[str], log: Path) -> None:
        self.log = open(log, "w")
        self.proc = subprocess.Popen([sys.executable, "-m", "mrnav_sim.bringup", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, cwd=REPO)
        self.progress: list[tuple[float, float]] = []
        self.started = False
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.log.write(line)
            self.started |= "simulated time started" in line
            m = PROGRESS.match(line)
            if m:
                t, factor = float(m[1]), float(m[2])
                self.progress.append((t, t / factor))

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            time.sleep(0.2)  # the reader thread's last lines
            self.log.close()


def stall(launcher: Launcher, seconds: float, at: float, timeout: float) -> None:
    """SIGSTOP ``launcher`` for ``seconds`` once its progress shows simulated time past ``at``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and launcher.proc.poll() is None:
        if launcher.progress and launcher.progress[-1][0] >= at:
            launcher.proc.send_signal(signal.SIGSTOP)
            time.sleep(seconds)
            launcher.proc.send_signal(signal.SIGCONT)
            return
        time.sleep(0.05)


def pace(progress: list[tuple[float, float]], T: float, segment: int) -> list[float]:
    """Wall time per step [ms] in each ``segment`` of steps, interpolated between the progress lines (each says
    simulated time t and the real-time factor since the start: wall = t / factor; the start is (0, 0))."""
    if not progress:
        return []
    steps = np.array([0.0] + [t / T for t, _ in progress])
    wall = np.array([0.0] + [w for _, w in progress])
    out = []
    for a in np.arange(0, steps[-1], segment):
        b = min(a + segment, steps[-1])
        if b - a < segment / 4:
            continue
        out.append(1e3 * (np.interp(b, steps, wall) - np.interp(a, steps, wall)) / (b - a))
    return out


def bag_check(run: Path, T: float, segment: int) -> dict:
    """Missing steps and duplicates per topic class in ``run``'s bag, and the recorder's pace by segment."""
    from rosbags.highlevel import AnyReader

    metrics = json.loads((run / "metrics.json").read_text())
    last = round(metrics["sim_time_s"] / T)
    stamps: dict[str, list[int]] = defaultdict(list)
    recv: list[tuple[int, int]] = []
    with AnyReader([run / "bag"]) as bag:
        conns = [c for c in bag.connections if c.topic.rsplit("/", 1)[-1] in CLASSES]
        for conn, t_ns, raw in bag.messages(connections=conns):
            sec, nanosec = struct.unpack_from("<iI", raw, 4)  # the header stamp (Clock: its clock)
            k = round((sec + nanosec * 1e-9) / T)
            stamps[conn.topic].append(k)
            if conn.topic == "/mrnav/fleet_step":
                recv.append((k, t_ns))
    missing, dups = defaultdict(int), defaultdict(int)
    for topic, ks in stamps.items():
        leaf = topic.rsplit("/", 1)[-1]
        missing[leaf] += len(set(range(last + 1)) - set(ks))
        dups[leaf] += len(ks) - len(set(ks))
    recv.sort()
    ks = np.array([k for k, _ in recv])
    ts = np.array([t for _, t in recv]) * 1e-6
    recorder = [float(np.median(np.diff(ts[(ks >= a) & (ks < a + segment)])))
                for a in range(0, last + 1, segment) if ((ks >= a) & (ks < a + segment)).sum() > segment / 4]
    return {"steps": last + 1, "missing": dict(missing), "dups": dict(dups), "recorder": recorder}


def run_one(mode: str, bag: bool, scenario: Path, out: Path, args) -> dict:
    from mrnav_sim.ros.domain import pick_domain_id, release_domain_id

    common = ["--scenario", str(scenario), "--no-plots", "--overwrite", "--timeout", str(args.timeout),
              *([] if bag else ["--no-bag"])]
    t0 = time.monotonic()
    domain = None
    if mode == "split":  # both launchers on one domain, held by this process meanwhile (as bench/graph.py does)
        domain = pick_domain_id()
        common += ["--domain-id", str(domain)]
        sim = Launcher([*common, "--out", str(out), "--only", "planner,sim"], out.with_suffix(".log"))
        ctl = Launcher([*common, "--out", str(out) + "-controllers", "--only", "controllers"],
                       out.with_suffix(".controllers.log"))
        launchers = [sim, ctl]
    else:
        sim = Launcher([*common, "--out", str(out), "--compose", mode], out.with_suffix(".log"))
        launchers = [sim]
    if args.stall > 0:
        stall(sim, args.stall, args.stall_at, args.timeout)
    codes = [launcher.wait(args.timeout + 60) for launcher in launchers]
    if domain is not None:
        release_domain_id(domain)
    T = float(yaml.safe_load(scenario.read_text()).get("sample_time", 0.1))
    result = {"mode": mode, "bag": bag, "codes": codes, "command_s": time.monotonic() - t0,
              "pace": pace(sim.progress, T, args.segment)}
    if (out / "metrics.json").exists():
        metrics = json.loads((out / "metrics.json").read_text())
        result["wall_s"], result["rtf"] = metrics["wall_time_s"], metrics["real_time_factor"]
        result["all_reached"] = metrics["all_reached"]
        if bag:
            result.update(bag_check(out, T, args.segment))
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", type=Path, default=REPO / "config" / "long_open_field.yaml",
                    help="scenario to run (default config/long_open_field.yaml)")
    ap.add_argument("--lanes", type=int, default=0, help="N robots on parallel 40 m lanes instead of --scenario")
    ap.add_argument("--modes", nargs="+", default=["all", "none", "split"], choices=["all", "controllers", "none",
                                                                                   "split"],
                    help="--compose modes to run (split: two launchers, --only sim and --only controllers)")
    ap.add_argument("--bag", nargs="+", default=["bag", "no-bag"], choices=["bag", "no-bag"],
                    help="with and/or without the rosbag2 recording (default both)")
    ap.add_argument("--stall", type=float, default=0.0, help="[s] SIGSTOP the recording launcher this long")
    ap.add_argument("--stall-at", type=float, default=100.0, help="[s of simulated time] when to stall it")
    ap.add_argument("--segment", type=int, default=1000, help="steps per segment of the pace columns")
    ap.add_argument("--timeout", type=float, default=900.0, help="[s] of wall time per run (default 900)")
    ap.add_argument("--keep", action="store_true", help="keep the runs' folders (bags included) in /tmp; by "
                    "default they are removed at the end")
    args = ap.parse_args()
    from bench_args import at_least, refused

    lanes_given = "--lanes" in sys.argv[1:] or any(a.startswith("--lanes=") for a in sys.argv[1:])
    if refused([at_least("--lanes", args.lanes, 1) if lanes_given else None,
                None if lanes_given or args.scenario.is_file() else f"--scenario: no scenario file {args.scenario}",
                at_least("--segment", args.segment, 1),
                None if args.timeout > 0 else f"--timeout must be > 0 s, got {args.timeout:g}"]):
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="mrnav-long-"))
    scenario = args.scenario
    if args.lanes:
        scenario = tmp / "lanes.yaml"
        scenario.write_text(yaml.safe_dump(lanes_scenario(args.lanes)))
    print(f"long missions: {scenario.name}, modes {' '.join(args.modes)}, {' '.join(args.bag)}"
          f"{f', launcher stalled {args.stall} s at t = {args.stall_at} s' if args.stall else ''}; "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; runs in {tmp}", flush=True)
    rows = []
    for mode in args.modes:
        for bag in args.bag:
            r = run_one(mode, bag == "bag", scenario, tmp / f"{mode}-{bag}", args)
            rows.append(r)
            seg = " ".join(f"{x:.2f}" for x in r["pace"])
            lost = (" ".join(f"{c} {r['missing'].get(c, 0)}" for c in CLASSES) if "missing" in r else "-")
            print(f"{mode:11s} {bag:6s} exit {','.join(map(str, r['codes']))}  steps {r.get('steps', '-')}  "
                  f"mission wall {r.get('wall_s', float('nan')):.1f} s (x{r.get('rtf', float('nan')):.1f})\n"
                  f"    wall per step [ms] by {args.segment} steps: {seg}\n"
                  + (f"    recorder's receive interval [ms], medians by {args.segment} steps: "
                     f"{' '.join(f'{x:.2f}' for x in r['recorder'])}\n"
                     f"    missing steps: {lost}; duplicates: "
                     f"{' '.join(f'{c} {n}' for c, n in sorted(r['dups'].items()) if n) or 'none'}\n"
                     if "missing" in r else ""), flush=True)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.keep:
        print(f"runs kept in {tmp}")
    else:  # (a run with the bag leaves tens of MB; --lanes 100 far more)
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    lost_any = any(sum(r.get("missing", {}).values()) for r in rows)
    failed = any(any(c != 0 for c in r["codes"]) for r in rows)
    return 1 if lost_any or failed else 0


if __name__ == "__main__":
    sys.exit(main())
