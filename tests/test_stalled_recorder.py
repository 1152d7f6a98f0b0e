"""A bag recorder whose process stops for hundreds of steps loses none of the simulator's per-step messages.

A reliable, volatile, KEEP_LAST writer repairs what a reader missed only from what its history still holds. When
the recorder's process does not run for a while (a loaded machine: a 350 ms stall was measured in a
``--compose none`` run of 9000 steps, docs/benchmarks/graph.md "Missions beyond 2000 steps"), its DDS transport
queue fills, later samples are dropped on the way, and the writer repairs them once the reader answers again; a
sample the writer's history has already pushed out is lost for good. With the simulator's ``/clock`` at depth 10
and ``/<robot>/odom`` and ``ground_truth`` at depth 100, that run's bag lacked 2 steps of odometry per robot and
another run's 52 ``/clock`` samples. The recorder's own history matters too: a KEEP_LAST reader drops its oldest
sample not yet taken when full, and the repair comes in a burst (at the recorder's former depth 1000, a 3 s stall of
the launcher cost thousands of steps; at 2000, 0 and 18). Here the recorder's process is stopped (SIGSTOP) while the
simulator runs ``STEPS`` lockstep steps: more than the former depths plus what the transport queues (with the
writers at 100 and 10 it lacked 580 to 680 of 800 odometry samples; with the reader at 1000, 316 of 1500), fewer
than ``topics.RECORD``.
"""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import threading
from pathlib import Path

from mrnav_sim.ros import topics
from mrnav_sim.ros.ros_conversions import time_msg
from mrnav_msgs.msg import WheelVelocities
from rosutil import make_executor, spin_until
from test_sim_node import T, Driver, start_sim, scenario_file  # noqa: F401 - the fixture is used by name

STEPS = 1500  # lockstep steps while the recorder is stopped: > 1000 + the transport queue, < topics.RECORD.depth
WARMUP = 20  # steps before the stop, and until the recorder has a message on each topic (its subscriptions matched)
HANG_GUARD = 60.0  # [s] only bounds a hang (a repair waits for the writers' heartbeats)
RECORDED = ("/rover/odom", "/rover/ground_truth", "/clock")
HELPER = Path(__file__).with_name("stalled_recorder.py")


def _steps_in_bag(bag: Path) -> dict[str, set[int]]:
    """Topic -> the steps (stamp / T) of its messages in the bag (header stamp, or Clock's ``clock``: CDR bytes 4-12)."""
    from rosbags.highlevel import AnyReader

    steps: dict[str, set[int]] = {t: set() for t in RECORDED}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic in RECORDED]
        for conn, _, raw in reader.messages(connections=conns):
            sec, nanosec = struct.unpack_from("<iI", raw, 4)
            steps[conn.topic].add(round((sec + nanosec * 1e-9) / T))
    return steps


class Lines:
    """The lines a process prints, read on a thread (waited on by condition, never by a blocking read)."""

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        threading.Thread(target=lambda: [self.lines.append(line.strip()) for line in stream], daemon=True).start()


def test_a_stopped_recorder_gets_every_step_once_it_runs_again(rclpy_context, python_exe, ros_env, scenario_file,
                                                                tmp_path):
    assert STEPS < topics.RECORD.depth
    bag = tmp_path / "bag"
    recorder = subprocess.Popen([python_exe, str(HELPER), str(bag), str(T), str(STEPS), *RECORDED], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    said = Lines(recorder.stdout)
    driver = Driver(rclpy_context)
    driver.command = (0.2, 0.2)
    driver.answer_until = WARMUP * T  # the simulator then waits at step WARMUP for its command
    ex = make_executor(rclpy_context, driver)
    sim = start_sim(python_exe, ros_env, scenario_file, tmp_path, driver, ex, max_sim_time=STEPS * T)
    stopped = False
    try:
        spin_until(ex, lambda: "ready" in said.lines, HANG_GUARD, "the recorder's first message on each topic")
        spin_until(ex, lambda: driver.last_stamp() >= WARMUP * T - 1e-9, HANG_GUARD, f"step {WARMUP}")
        os.kill(recorder.pid, signal.SIGSTOP)
        stopped = True
        stopped_at = round(driver.last_stamp() / T)  # (later than WARMUP if a subscription matched late)
        driver.answer_until = float("inf")
        cmd = WheelVelocities(left=0.2, right=0.2)
        cmd.header.stamp = time_msg(driver.last_stamp())
        cmd.header.frame_id = driver.frame_id
        driver.pub.publish(cmd)  # the step the simulator waits on; the driver answers the next ones itself
        spin_until(ex, lambda: driver.last_stamp() >= STEPS * T - 1e-9, HANG_GUARD, f"{STEPS} steps")
        os.kill(recorder.pid, signal.SIGCONT)
        stopped = False
        try:
            recorder.wait(timeout=HANG_GUARD)  # it ends once every topic holds every step (repaired by the writers)
        except subprocess.TimeoutExpired:
            recorder.send_signal(signal.SIGINT)  # it closes the bag with what it got: the assertions say what is lost
            recorder.wait(timeout=30)
    finally:
        if stopped:
            os.kill(recorder.pid, signal.SIGCONT)
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
        code = sim.stop()
    assert code == 0, sim.output()
    assert "done" in said.lines, "\n".join(said.lines)
    recorded = _steps_in_bag(bag)
    for topic in RECORDED:
        first = min(recorded[topic], default=STEPS)
        assert first <= stopped_at, f"{topic}: nothing recorded before the recorder was stopped"
        missing = sorted(set(range(first, STEPS + 1)) - recorded[topic])
        assert not missing, (f"{topic}: {len(missing)} of the steps {first} to {STEPS} missing from the bag, "
                             f"e.g. {missing[:5]}")
