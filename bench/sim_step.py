#!/usr/bin/env python3
"""Benchmark of the simulator: the kinematic model step, and the lockstep round trip between two processes.

Run from the repository root::

    .venv/bin/python bench/sim_step.py            # or: make bench

Part (a) times :func:`mrnav_sim.model.kinematics.step` vectorised over N = 1, 10,
100 and 1000 robots, next to a naive per-robot Python loop of the same
equations (Eqs. 1 to 3 with curvature-keeping saturation) on the same inputs;
both results are checked to agree.

Part (b) starts ``sim_node`` as a real process on a private ROS domain
(:func:`mrnav_sim.ros.domain.pick_domain_id`, never the default domain) in
lockstep mode with a one-robot and a ten-robot scenario written to a temporary
directory. This process is the driver: it answers every odometry sample with
a wheel command stamped with that sample's stamp, as a controller does. The
round trip of a step is measured at the driver as the wall time between the
arrival of robot 0's odometry of step k and of step k+1, i.e. one full cycle
odometry out -> command back -> simulator step -> odometry out. The peak RSS
of the simulator process is read from ``/proc/<pid>/status`` (VmHWM).

Prints Markdown tables and the machine. Figures depend on the machine load:
they are measurements, not assertions. Child processes are stopped on exit,
on Ctrl-C and on SIGTERM, and die with this process (PR_SET_PDEATHSIG) even if
it is killed.
"""
from __future__ import annotations

import argparse
import ctypes
import math
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import yaml

from mrnav_sim.model.kinematics import RobotParams, step

T = 0.1                       # sample time of the lockstep scenarios [s]
MODEL_SIZES = (1, 10, 100, 1000)
MODEL_REPEATS = 7             # timing repeats per size; the median is reported
MODEL_BATCH_SECONDS = 0.12    # target wall time of one timing repeat [s]
WARMUP_STEPS = 30             # lockstep steps discarded before measuring
WINDOWS = 5                   # lockstep measurement windows per scenario
WINDOW_SECONDS = 2.0          # wall time of one window [s]
STARTUP_TIMEOUT = 60.0        # wall seconds allowed for the simulator to start and be discovered


# --------------------------------------------------------------------------- (a) the model step
def naive_step(state: list[list[float]], wheels: list[list[float]], dt: float, params: RobotParams) -> list[list[float]]:
    """Eqs. 1-3 (REP 103) with curvature-keeping saturation, one robot at a time in plain Python."""
    out = []
    vmax = params.max_wheel_speed
    two_pi = 2.0 * math.pi
    for (x, y, th), (vl, vr) in zip(state, wheels):
        peak = max(abs(vl), abs(vr))
        if peak > vmax:
            scale = vmax / peak
            vl, vr = vl * scale, vr * scale
        v = 0.5 * (vl + vr)
        th = th + (vr - vl) / params.wheel_base * dt
        out.append([x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, (th + math.pi) % two_pi - math.pi])
    return out


def _time_calls(fn: Callable[[], object], repeats: int, batch_seconds: float) -> float:
    """Median wall time [s] of one call of ``fn``, over ``repeats`` batches of about ``batch_seconds`` each."""
    fn()
    calls = 1
    while True:  # calibrate the batch size
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        elapsed = time.perf_counter() - t0
        if elapsed >= batch_seconds / 4 or calls >= 1 << 20:
            break
        calls *= 2
    calls = max(1, int(calls * batch_seconds / max(elapsed, 1e-9)))
    per_call = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        per_call.append((time.perf_counter() - t0) / calls)
    return statistics.median(per_call)


def bench_model() -> list[dict]:
    params = RobotParams()
    rng = np.random.default_rng(20240611)
    rows = []
    for n in MODEL_SIZES:
        state = np.column_stack([rng.uniform(0, 7, n), rng.uniform(0, 7, n), rng.uniform(-math.pi, math.pi, n)])
        wheels = rng.uniform(-1.3, 1.3, (n, 2))  # some beyond max_wheel_speed, so saturation is exercised
        state_l, wheels_l = state.tolist(), wheels.tolist()
        vec = step(state, wheels, T, params)
        ref = np.asarray(naive_step(state_l, wheels_l, T, params))
        dyaw = np.abs(((vec[:, 2] - ref[:, 2]) + math.pi) % (2 * math.pi) - math.pi)
        if not (np.allclose(vec[:, :2], ref[:, :2], atol=1e-12) and np.all(dyaw < 1e-12)):
            raise RuntimeError(f"naive loop and kinematics.step disagree for N = {n}")
        t_vec = _time_calls(lambda: step(state, wheels, T, params), MODEL_REPEATS, MODEL_BATCH_SECONDS)
        t_loop = _time_calls(lambda: naive_step(state_l, wheels_l, T, params), MODEL_REPEATS, MODEL_BATCH_SECONDS)
        rows.append({"n": n, "t_vec": t_vec, "t_loop": t_loop})
    return rows


def print_model_table(rows: list[dict]) -> None:
    print("## (a) Model step: `kinematics.step` vectorised vs a per-robot Python loop\n")
    print(f"Median of {MODEL_REPEATS} timed batches of ~{MODEL_BATCH_SECONDS:g} s each; T = {T} s; "
          "random poses and wheel speeds up to 1.3 m/s (saturation active).\n")
    print("| N robots | vectorised µs/step | vectorised steps/s | vectorised robot-steps/s "
          "| loop µs/step | loop steps/s | loop robot-steps/s | vectorised speed-up |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        n, tv, tl = r["n"], r["t_vec"], r["t_loop"]
        print(f"| {n} | {tv * 1e6:.1f} | {1 / tv:,.0f} | {n / tv:,.0f} | {tl * 1e6:.1f} | {1 / tl:,.0f} "
              f"| {n / tl:,.0f} | {tl / tv:.2f}x |")
    print()


# --------------------------------------------------------------------------- (b) the lockstep round trip
def scenario_doc(n: int) -> dict:
    """A valid scenario of ``n`` robots in a row, 2 m apart, no obstacles."""
    width = 2.0 * n + 1.0
    robots = [{"name": f"r{i}", "start": [1.0 + 2.0 * i, 2.0, 0.0], "goal": [1.0 + 2.0 * i, 18.0]} for i in range(n)]
    return {"name": f"bench-{n}-robots", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": width, "ymax": 20.0},
            "sample_time": T, "robots": robots}


try:
    _LIBC: Optional[ctypes.CDLL] = ctypes.CDLL(None, use_errno=True)  # loaded before any fork
except OSError:
    _LIBC = None


def _die_with_parent() -> None:
    """preexec_fn: ask Linux to SIGTERM the child when this process dies, whatever the cause."""
    if _LIBC is not None and sys.platform.startswith("linux"):
        _LIBC.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG; elsewhere the finally blocks stop the child


class SimProcess:
    """``python -m mrnav_sim.sim.sim_node`` as a child process with its log in a file."""

    def __init__(self, scenario: Path, env: dict, log: Path) -> None:
        self.log_path = log
        self._log = open(log, "w")
        cmd = [sys.executable, "-m", "mrnav_sim.sim.sim_node", "--ros-args",
               "-p", f"scenario:={scenario}", "-p", "autostart:=false", "-p", "command_deadline:=5.0",
               "-p", "watchdog_timeout:=5.0", "-p", "idle_period:=0.05"]
        # Own process group: a terminal Ctrl-C reaches only us, and we stop the child in order.
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     preexec_fn=_die_with_parent, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def peak_rss_kib(self) -> Optional[int]:
        """VmHWM (peak resident set size) [KiB] of the running simulator, or None if unavailable."""
        try:
            for line in Path(f"/proc/{self.pid}/status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
        except OSError:
            return None
        return None

    def stop(self, timeout: float = 10.0) -> Optional[int]:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode

    def tail(self, lines: int = 20) -> str:
        if not self._log.closed:
            self._log.flush()
        return "\n".join(self.log_path.read_text().splitlines()[-lines:])


def bench_lockstep(n_robots: int, domain_id: int, env: dict, workdir: Path, executor_kind: str = "events") -> dict:
    """Drive sim_node with ``n_robots`` robots in lockstep from this process and measure the round trip.

    ``executor_kind`` is the executor of both sides: "events" (rclpy's EventsExecutor, what mrnav nodes use)
    or "single_threaded" (the classic Python SingleThreadedExecutor), via ``MRNAV_EXECUTOR``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    from mrnav_msgs.msg import SimStatus, WheelVelocities
    from nav_msgs.msg import Odometry

    from mrnav_sim.ros import topics

    scenario = workdir / f"bench_{n_robots}.yaml"
    scenario.write_text(yaml.safe_dump(scenario_doc(n_robots), sort_keys=False))
    names = [f"r{i}" for i in range(n_robots)]

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("sim_step_bench_driver", context=ctx)
    env = {**env, "MRNAV_EXECUTOR": executor_kind}
    os.environ["MRNAV_EXECUTOR"] = executor_kind
    from mrnav_sim.ros.node_main import make_executor

    executor = make_executor(ctx)
    executor.add_node(node)
    arrivals: dict[int, float] = {}   # step -> wall time [s] of robot 0's first odometry of that step
    seen = [False] * n_robots
    last_step = [-1]
    status: list[SimStatus] = []
    pubs = []
    for i, name in enumerate(names):
        pub = node.create_publisher(WheelVelocities, f"/{name}/{topics.WHEEL_CMD}", topics.STREAM)
        pubs.append(pub)
        frame = topics.base_frame(name)

        def on_odom(msg: Odometry, i=i, pub=pub, frame=frame) -> None:
            now = time.perf_counter()
            seen[i] = True
            cmd = WheelVelocities(left=0.20, right=0.25)
            cmd.header.stamp = msg.header.stamp
            cmd.header.frame_id = frame
            pub.publish(cmd)
            if i == 0:
                k = round((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9) / T)
                arrivals.setdefault(k, now)
                last_step[0] = max(last_step[0], k)

        node.create_subscription(Odometry, f"/{name}/{topics.ODOM}", on_odom, topics.STREAM)
    node.create_subscription(SimStatus, topics.SIM_STATUS, status.append, topics.STREAM)
    client = node.create_client(Trigger, topics.SIM_START_SERVICE)

    sim = SimProcess(scenario, env, workdir / f"sim_{n_robots}.log")

    def spin_until(pred: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not pred():
            if not sim.alive():
                raise RuntimeError(f"sim_node exited ({sim.proc.returncode}) while waiting for {what}:\n{sim.tail()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"timed out after {timeout:g} s waiting for {what}:\n{sim.tail()}")
            executor.spin_once(timeout_sec=0.01)

    try:
        t_launch = time.perf_counter()
        spin_until(lambda: all(node.count_publishers(f"/{n}/{topics.ODOM}") >= 1 for n in names)
                   and all(p.get_subscription_count() >= 1 for p in pubs), STARTUP_TIMEOUT,
                   "discovery of the simulator")
        spin_until(client.service_is_ready, STARTUP_TIMEOUT, "the start service")
        started = False
        while not started:
            future = client.call_async(Trigger.Request())
            spin_until(future.done, 10.0, "the start service answer")
            started = future.result().success
        t_ready = time.perf_counter()
        spin_until(lambda: last_step[0] >= WARMUP_STEPS, 60.0, f"{WARMUP_STEPS} warm-up steps")

        window_rates = []
        first_step = last_step[0]
        for _ in range(WINDOWS):
            k0, t0 = last_step[0], time.perf_counter()
            while time.perf_counter() - t0 < WINDOW_SECONDS:
                executor.spin_once(timeout_sec=0.01)
            k1, t1 = last_step[0], time.perf_counter()
            window_rates.append((k1 - k0) / (t1 - t0))
        final_step = last_step[0]
        rss = sim.peak_rss_kib()
        # Make sure at least one status after the measurement has arrived (status_every = 10 steps).
        n_status = len(status)
        spin_until(lambda: len(status) > n_status, 10.0, "a final sim status")
        missed = sum(status[-1].missed_deadlines)
        if not sim.alive():
            raise RuntimeError(f"sim_node died during the measurement:\n{sim.tail()}")
    finally:
        code = sim.stop()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    if code != 0:
        raise RuntimeError(f"sim_node exited with code {code}:\n{sim.tail()}")
    rtts = [arrivals[k + 1] - arrivals[k] for k in range(first_step, final_step) if k in arrivals and k + 1 in arrivals]
    rtts_ms = np.asarray(rtts) * 1e3
    rate = (final_step - first_step) / (WINDOWS * WINDOW_SECONDS)
    return {"executor": executor_kind, "n": n_robots, "steps": final_step - first_step, "rate": statistics.median(window_rates),
            "rate_min": min(window_rates), "rate_max": max(window_rates), "rate_all": rate,
            "mean": float(rtts_ms.mean()), "median": float(np.median(rtts_ms)),
            "p95": float(np.percentile(rtts_ms, 95)), "max": float(rtts_ms.max()), "rss_kib": rss,
            "missed": missed, "startup": t_ready - t_launch}


def print_lockstep_table(rows: list[dict]) -> None:
    print("## (b) Lockstep round trip between two processes (sim_node <-> driver)\n")
    print(f"sim_node as a child process, lockstep, T = {T} s; the driver (this process, same executor as the "
          f"simulator) answers every odometry sample at once. {WARMUP_STEPS} warm-up steps, then "
          f"{WINDOWS} windows of {WINDOW_SECONDS:g} s; round trip = wall time between robot 0's odometry of "
          "step k and of step k+1 at the driver.\n")
    print("| executor | robots | steps measured | steps/s (median of windows) [min-max] | round trip mean ms | median ms "
          "| p95 ms | max ms | real-time factor at T = 0.1 s | missed deadlines | sim peak RSS (VmHWM) | start-up s |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        rss = f"{r['rss_kib'] / 1024:.1f} MiB" if r["rss_kib"] else "n/a"
        print(f"| {r['executor']} | {r['n']} | {r['steps']} | {r['rate']:.0f} [{r['rate_min']:.0f}-{r['rate_max']:.0f}] "
              f"| {r['mean']:.2f} | {r['median']:.2f} | {r['p95']:.2f} | {r['max']:.2f} | {r['rate'] * T:.1f}x "
              f"| {r['missed']} | {rss} | {r['startup']:.1f} |")
    print()


# --------------------------------------------------------------------------- machine and main
def machine() -> str:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    try:
        load = "%.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        load = "n/a"
    rmw = os.environ.get("RMW_IMPLEMENTATION", "default")
    try:
        from rclpy.utilities import get_rmw_implementation_identifier
        rmw = get_rmw_implementation_identifier()
    except Exception:  # noqa: BLE001
        pass
    return (f"Machine: nproc {usable} (os.cpu_count {os.cpu_count()}), {cpu}; Python {platform.python_version()} "
            f"({platform.python_implementation()}), numpy {np.__version__}, {platform.system()} {platform.release()}, "
            f"RMW {rmw}; load average at start {load}")


def _raise_keyboard_interrupt(signum, _frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: Optional[list[str]] = None) -> int:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args(argv)  # no options; --help says so
    signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)  # run the finally blocks on SIGTERM too
    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    t_start = time.perf_counter()
    print("# mrnav simulator benchmark (bench/sim_step.py)\n")
    print(machine() + "\n")
    try:
        print_model_table(bench_model())
        sys.stdout.flush()
        domain_id = pick_domain_id()
        env = ros_environment(domain_id)
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        with tempfile.TemporaryDirectory(prefix="mrnav-bench-") as tmp:
            rows = [bench_lockstep(n, domain_id, env, Path(tmp), kind)
                    for n in (1, 10) for kind in ("single_threaded", "events")]
        print(f"Private ROS domain {domain_id}.\n")
        print_lockstep_table(rows)
    except KeyboardInterrupt:
        print("\ninterrupted; child processes stopped", file=sys.stderr)
        return 130
    except RuntimeError as exc:
        print(f"benchmark failed: {exc}", file=sys.stderr)
        return 1
    print(f"Total benchmark wall time: {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
