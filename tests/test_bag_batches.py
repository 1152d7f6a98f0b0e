"""The bag recorder takes the containers' per-robot step topics from their batches, and loses nothing.

Unit part: a batch row re-made into a per-robot message's CDR bytes (mrnav_sim.record.batch_rows) decodes to
exactly the message the codec fills. Graph part: the real container process runs the paper mission up to a
pause at step ``PAUSE_STEP``, with two recorders in this test's process on the same graph: one as the launcher
makes it (per-robot step topics from batches) and one subscribing every per-robot topic, as the recorder did
before batches (``batches=False``; it is also any other per-robot reader, ``ros2 topic echo``). Both bags must
hold, per topic, the same messages in the same order (receive stamps apart). With ``--compose controllers`` the
simulator runs alone, publishes no batches, and its topics are subscribed per robot.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from conftest import REPO
from rosutil import NodeProcess, params, spin_until

from mrnav_msgs.msg import TrackingError, WheelVelocities
from nav_msgs.msg import Odometry

from mrnav_sim.record.bag_types import ensure_type, make_typestore
from mrnav_sim.record.batch_rows import RowSerializer
from mrnav_sim.ros import topics
from mrnav_sim.ros.batch_codec import OdometryCodec, TrackingErrorCodec, WheelVelocitiesCodec
from mrnav_sim.ros.ros_conversions import time_msg
from mrnav_sim.sim.sim_node import SimNode

HANG_GUARD = 90.0  # [s] only bounds a hang
SCENARIO = REPO / "config" / "paper_three_robots.yaml"
ROBOTS = ("robot1", "robot2", "robot3")
T = 0.1  # [s] the scenario's sample time
PAUSE_STEP = 120  # the simulator pauses here: the lanes carry steps 0 .. PAUSE_STEP - 1
LANES = {"odom": Odometry, "ground_truth": Odometry, "wheel_cmd": WheelVelocities, "tracking_error": TrackingError}


# ------------------------------------------------------------------ rows as CDR bytes
def _odometry(robot, t, pose, v, omega):
    return SimNode._fill(OdometryCodec.new_message(robot), time_msg(t), list(pose), v, omega)


def _decoded_rows(codec, sent, robots):
    rows = codec.Rows()
    for robot, msg in zip(robots, sent):
        rows.add(robot, msg)
    batch = deserialize_message(serialize_message(rows.message()), codec.batch_type)  # as a recorder takes it
    serializer = RowSerializer(codec)
    return [(robot, deserialize_message(data, codec.msg_type)) for robot, data in serializer.rows(batch)], serializer


def test_odometry_rows_decode_to_the_published_messages():
    robots = [f"robot{i}" for i in range(1, 40)] + ["a_much_longer_robot_name"]  # another frame length: its template
    sent = [_odometry(r, 0.1 * i, (0.5 * i, -1.25 * i, 0.01 * i - 3.0), 0.02 * i, -0.03 * i)
            for i, r in enumerate(robots)]
    sent[3].pose.pose.position.x = math.nan  # a NaN goes through as itself
    got, serializer = _decoded_rows(OdometryCodec, sent, robots)
    assert [r for r, _ in got] == robots
    for (_, msg), original in zip(got[4:], sent[4:]):
        assert msg == original
    assert math.isnan(got[3][1].pose.pose.position.x) and got[3][1].pose.pose.position.y == sent[3].pose.pose.position.y
    assert all(t.runs is not None for t in serializer._templates.values())  # no row fell back to rclpy


def test_odometry_rows_with_and_without_covariances_decode_to_the_published_messages():
    """Exact odometry's all-zero covariances travel as empty columns: both row paths read them as zeros; a batch
    with covariances (disturbances on) carries them row by row."""
    robots = ["robot1", "robot2"]
    exact = [_odometry(r, 0.1, (1.0 + i, 2.0, 0.3), 0.2, 0.1) for i, r in enumerate(robots)]
    noisy = [_odometry(r, 0.1, (1.0 + i, 2.0, 0.3), 0.2, 0.1) for i, r in enumerate(robots)]
    for i, msg in enumerate(noisy):
        SimNode._fill_covariance(msg, [1e-6 * (i + 1), 2e-6, 3e-6])
        SimNode._fill_twist_covariance(msg, [4e-6, 5e-6 * (i + 1)])
    for sent in (exact, noisy):
        got, serializer = _decoded_rows(OdometryCodec, sent, robots)
        assert [msg for _, msg in got] == sent
        rows = OdometryCodec.Rows()
        for robot, msg in zip(robots, sent):
            rows.add(robot, msg)
        batch = deserialize_message(serialize_message(rows.message()), OdometryCodec.batch_type)
        assert [deserialize_message(data, Odometry) for _, data in serializer.row_by_row(batch)] == sent


def test_command_and_error_rows_decode_to_the_published_messages():
    cmds = []
    for i, frame in enumerate(("robot1/base_link", "robot2/base_link", "robot3/base_link", "elsewhere")):
        cmd = WheelVelocities(left=0.1 * i - 0.2, right=-0.3 * i)
        cmd.header.stamp, cmd.header.frame_id = time_msg(2.5 + i), frame
        cmds.append(cmd)
    robots = ["robot1", "robot2", "robot3", "robot1"]  # robot1 twice: in its own frame, then in another one
    got, serializer = _decoded_rows(WheelVelocitiesCodec, cmds, robots)
    assert [m for _, m in got] == cmds and len(serializer._templates) == 4
    errs = []
    for i in range(3):
        err = TrackingError(**{name: (k + 1) * 0.01 * (i + 1) * (-1) ** k
                               for k, name in enumerate(TrackingErrorCodec.VALUES)})
        err.header.stamp, err.header.frame_id = time_msg(7.0 + i), topics.MAP_FRAME
        errs.append(err)
    got, _ = _decoded_rows(TrackingErrorCodec, errs, ROBOTS)
    assert [m for _, m in got] == errs


def _rows_and_reference(codec, sent, robots):
    """(vectorised rows, row-by-row rows, rclpy's bytes of each sent message, rosbags' bytes of each)."""
    rows = codec.Rows()
    for robot, msg in zip(robots, sent):
        rows.add(robot, msg)
    batch = deserialize_message(serialize_message(rows.message()), codec.batch_type)
    serializer = RowSerializer(codec)
    store, name = make_typestore(), f"{codec.msg_type.__module__.split('.')[0]}/msg/{codec.msg_type.__name__}"
    ensure_type(store, name)
    rclpy_bytes = [serialize_message(msg) for msg in sent]
    rosbags_bytes = [bytes(store.serialize_cdr(store.deserialize_cdr(b, name), name)) for b in rclpy_bytes]
    return serializer.rows(batch), serializer.row_by_row(batch), rclpy_bytes, rosbags_bytes


def test_rows_are_the_bytes_rclpy_serialises_with_the_padding_zeroed():
    """A batch's rows, made all at once, are byte for byte those made one by one, and those of rclpy's own
    serialisation of each per-robot message, but for the alignment padding: zero here, as rosbags writes it
    (rclpy leaves whatever was in memory there)."""
    robots = [f"r{i:03d}" for i in range(100)] + ["a_much_longer_robot_name", "r7"]  # three frame lengths
    odoms = [_odometry(r, 0.1 * i, (0.5 * i, -1.25 * i, 0.01 * i - 3.0), 0.02 * i, -0.03 * i)
             for i, r in enumerate(robots)]
    odoms[5].twist.twist.angular.z = math.inf
    cmds = []
    for i, r in enumerate(robots):
        cmd = WheelVelocities(left=0.1 * i - 0.2, right=-0.3 * i)
        cmd.header.stamp, cmd.header.frame_id = time_msg(2.5 + i), f"{r}/base_link" if i % 9 else "elsewhere"
        cmds.append(cmd)
    errs = []
    for i in range(len(robots)):
        err = TrackingError(**{name: (k + 1) * 0.01 * (i + 1) * (-1) ** k
                               for k, name in enumerate(TrackingErrorCodec.VALUES)})
        err.header.stamp, err.header.frame_id = time_msg(7.0 + i), topics.MAP_FRAME
        errs.append(err)
    padded = 0
    for codec, sent in ((OdometryCodec, odoms), (WheelVelocitiesCodec, cmds), (TrackingErrorCodec, errs)):
        fast, slow, by_rclpy, by_rosbags = _rows_and_reference(codec, sent, robots)
        assert fast == slow
        assert [r for r, _ in fast] == robots
        for (_, data), ours_ref, canonical in zip(fast, by_rclpy, by_rosbags):
            assert data == canonical
            assert len(data) == len(ours_ref)
            assert all(a == b or a == 0 for a, b in zip(data, ours_ref))  # any other byte is rclpy's
            padded += sum(a != b for a, b in zip(data, ours_ref))
    assert padded < 8 * 3 * len(robots)  # at most a few padding bytes per message differ


def test_templates_made_ahead_serve_the_first_batch():
    """A recorder prepares each robot's template when it takes the robot's topic from batches: the first batch of
    the mission then makes none (each took about 0.5 ms, 100 robots x 4 lanes in the first step before)."""
    cmds = []
    for i, robot in enumerate(ROBOTS):
        cmd = WheelVelocities(left=0.5 * i, right=-0.25)
        cmd.header.stamp, cmd.header.frame_id = time_msg(1.0), topics.base_frame(robot)
        cmds.append(cmd)
    serializer = RowSerializer(WheelVelocitiesCodec)
    for robot in ROBOTS:
        serializer.prepare(robot)
    made = dict(serializer._templates)
    assert len(made) == len(ROBOTS)
    rows = WheelVelocitiesCodec.Rows()
    for robot, cmd in zip(ROBOTS, cmds):
        rows.add(robot, cmd)
    out = serializer.rows(rows.message())
    assert serializer._templates == made
    assert [deserialize_message(data, WheelVelocities) for _, data in out] == cmds


def test_rows_of_robots_not_asked_for_are_left_out():
    sent = [_odometry(r, 1.0, (1, 2, 3), 0, 0) for r in ROBOTS]
    rows = OdometryCodec.Rows()
    for robot, msg in zip(ROBOTS, sent):
        rows.add(robot, msg)
    out = RowSerializer(OdometryCodec).rows(rows.message(), {"robot2"})
    assert [r for r, _ in out] == ["robot2"] and deserialize_message(out[0][1], Odometry) == sent[1]


# ------------------------------------------------------------------ one graph, two recorders
def _member_args(kind: str, tmp: Path, robot: str = "") -> list[str]:
    common = ["-p", f"scenario:={SCENARIO}"]
    if kind == "planner":
        return ["--params-file", str(REPO / "config/planner.yaml"), *common,
                *params(report_file=tmp / "plan.json", use_sim_time=True)]
    if kind == "sim":
        return ["--params-file", str(REPO / "config/sim.yaml"), *common,
                *params(autostart=False, mode="lockstep", pause_at=PAUSE_STEP * T)]
    return ["--params-file", str(REPO / "config/controller.yaml"), "-r", f"__ns:=/{robot}", *common,
            *params(robot_name=robot, use_sim_time=True)]


def _start_graph(layout: str, tmp: Path, python_exe: str, env: dict) -> list[NodeProcess]:
    """The paper mission's nodes: all in one container (``all``) or the controllers in one (``controllers``)."""
    from mrnav_sim.ros.container import Member, write_spec

    controllers = [Member(f"controller_{r}", "controller", _member_args("controller", tmp, r), r, False)
                   for r in ROBOTS]
    alone = [] if layout == "all" else [("planner", "mrnav_planner.planner_node"), ("sim", "mrnav_sim.sim.sim_node")]
    members = controllers if alone else [Member("planner", "planner", _member_args("planner", tmp)),
                                         Member("sim", "sim", _member_args("sim", tmp)), *controllers]
    write_spec(tmp / "graph.json", members)
    procs = [NodeProcess(python_exe, module, _member_args(kind, tmp), env, tmp / f"{kind}.log")
             for kind, module in alone]
    procs.append(NodeProcess(python_exe, "mrnav_sim.ros.container", [], env, tmp / "container.log",
                             extra_args=("--spec", str(tmp / "graph.json"))))
    return procs


@pytest.fixture(scope="module", params=["all", "controllers"])
def two_bags(request, tmp_path_factory, python_exe, ros_env, ros_domain_id):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    from mrnav_msgs.msg import ControllerStatus, SimStatus
    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_recorder import BagRecorder

    layout = request.param
    tmp = tmp_path_factory.mktemp(f"bagbatches-{layout}")
    procs = _start_graph(layout, tmp, python_exe, ros_env)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        batched = BagRecorder(rclpy.create_node("rec_batched", context=ctx), BagWriter(tmp / "batched"))
        direct = BagRecorder(rclpy.create_node("rec_direct", context=ctx), BagWriter(tmp / "direct"), batches=False)
        probe = rclpy.create_node("probe", context=ctx)
        states, status = {}, []
        for r in ROBOTS:
            probe.create_subscription(ControllerStatus, f"/{r}/{topics.CONTROLLER_STATUS}",
                                      lambda m, r=r: states.__setitem__(r, m.state), topics.LATCHED)
        probe.create_subscription(SimStatus, topics.SIM_STATUS, status.append, topics.STREAM)
        start = probe.create_client(Trigger, topics.SIM_START_SERVICE)
        executor = SingleThreadedExecutor(context=ctx)
        for node in (batched.node, direct.node, probe):
            executor.add_node(node)
        lanes = {f"/{r}/{leaf}" for r in ROBOTS for leaf in LANES}
        last = [0.0]

        def ready() -> bool:
            for p in procs:
                assert p.alive(), p.output()[-3000:]
            if time.monotonic() - last[0] > 0.2:
                last[0] = time.monotonic()
                batched.discover()
                direct.discover()
            return (lanes <= batched.topics and lanes <= direct.topics
                    and all(direct._subs[t].get_publisher_count() > 0 for t in lanes)
                    and all(states.get(r) in (1, 2, 3, 4) for r in ROBOTS) and start.service_is_ready())

        spin_until(executor, ready, HANG_GUARD, "both recorders on every per-robot topic, controllers ready")
        # cmd_vel (wheel_cmd again, as a Twist) is on the graph but never recorded: its controllers send it only
        # while it is subscribed
        cmd_vel = {f"/{r}/{topics.CMD_VEL}" for r in ROBOTS}
        spin_until(executor, lambda: cmd_vel <= {name for name, _ in probe.get_topic_names_and_types()}, HANG_GUARD,
                   "every controller's cmd_vel publisher discovered")
        batched.discover()
        direct.discover()
        assert not cmd_vel & (batched.topics | direct.topics)
        calls = [start.call_async(Trigger.Request())]

        def started() -> bool:  # refused until the simulator has every plan (as the launcher, ask again)
            if calls[-1].done() and not calls[-1].result().success:
                calls.append(start.call_async(Trigger.Request()))
            return calls[-1].done() and calls[-1].result().success

        spin_until(executor, started, HANG_GUARD, "the simulator's start")
        spin_until(executor, lambda: any(not s.running and s.step == PAUSE_STEP for s in status), HANG_GUARD,
                   f"the pause at step {PAUSE_STEP}")

        def counts(recorder):
            return {t: recorder.writer.counts.get(t, 0) for t in lanes}

        # Every lane carries steps 0 .. PAUSE_STEP - 1; then both recorders must agree (a loss keeps them apart).
        spin_until(executor, lambda: min(counts(direct).values()) >= PAUSE_STEP and counts(batched) == counts(direct),
                   HANG_GUARD, "every step's per-robot messages in both bags")
        taken = {"batched": set(batched.batched), "subscribed": set(batched._subs) & lanes,
                 "switched": batched.switched}
        batched.close()
        direct.close()
    finally:
        for p in procs:
            p.stop()
        if ctx.ok():
            rclpy.shutdown(context=ctx)
    return layout, tmp, taken


def _messages(bag: Path) -> tuple[dict, dict]:
    """topic -> [(type, raw CDR)] in bag order, and topic -> offered QoS profiles."""
    from rosbags.highlevel import AnyReader

    out, qos = {}, {}
    with AnyReader([bag]) as reader:
        for conn in reader.connections:
            qos[conn.topic] = [(q.reliability.name, q.durability.name, q.depth) for q in conn.ext.offered_qos_profiles]
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append((conn.msgtype, raw))
    return out, qos


def test_the_recorder_takes_only_what_containers_batch(two_bags):
    layout, _, taken = two_bags
    inside = ("odom", "ground_truth", "wheel_cmd", "tracking_error") if layout == "all" else ("wheel_cmd",
                                                                                              "tracking_error")
    assert taken["batched"] == {f"/{r}/{leaf}" for r in ROBOTS for leaf in inside}
    # The simulator alone publishes no batch: its topics are subscribed per robot, as before.
    assert taken["subscribed"] == {f"/{r}/{leaf}" for r in ROBOTS for leaf in LANES if leaf not in inside}
    # The container makes its batch publishers before its nodes: no per-robot topic of it was subscribed one by
    # one first (with 100 robots that was 399 subscriptions made and dropped during the start).
    assert taken["switched"] == 0


def test_every_per_robot_message_is_in_the_bag_as_before(two_bags):
    _, tmp, _ = two_bags
    got, got_qos = _messages(tmp / "batched")
    want, want_qos = _messages(tmp / "direct")
    for r in ROBOTS:
        for leaf, msg_type in LANES.items():
            topic = f"/{r}/{leaf}"
            assert got_qos[topic] == want_qos[topic], topic
            assert len(got[topic]) == len(want[topic]) >= PAUSE_STEP, topic
            assert {ty for ty, _ in got[topic]} == {ty for ty, _ in want[topic]}, topic
            decoded = [deserialize_message(raw, msg_type) for _, raw in got[topic]]
            assert decoded == [deserialize_message(raw, msg_type) for _, raw in want[topic]], topic
            stamps = sorted({round((m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec) / T) for m in decoded})
            assert stamps == list(range(PAUSE_STEP)), topic
