"""Tests of the ros2cli-free topic inspector (mrnav_sim.inspect.cli) and its YAML formatter.

Pure layer: msg_format on real generated messages against hand-written ros2-echo YAML,
the hz statistics on synthetic receipt times, QoS choice, type import errors.
Process layer: a publisher node in this test process (private domain) and
``python -m mrnav_sim.inspect.cli`` as a child process on the same domain.
"""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from mrnav_sim.inspect.cli import (
    InspectError,
    RateMeter,
    build_parser,
    choose_qos_settings,
    import_message_class,
)
from mrnav_sim.inspect.msg_format import get_field, message_to_dict, message_to_yaml, value_to_yaml

PREFIX = "/inspect_test"
PLAN = f"{PREFIX}/plan"
CHATTER = f"{PREFIX}/chatter"
SERVICE_TRIGGER = f"{PREFIX}/start"
SERVICE_SET_BOOL = f"{PREFIX}/set_flag"
ODOM = f"{PREFIX}/odom"
BEST_EFFORT = f"{PREFIX}/clock"


# --------------------------------------------------------------------------- pure: formatting


def _odometry():
    from nav_msgs.msg import Odometry

    msg = Odometry()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 500_000_000
    msg.header.frame_id = "map"
    msg.child_frame_id = "robot1/base_link"
    msg.pose.pose.position.x = 1.5
    msg.pose.pose.position.y = -2.25
    msg.pose.pose.orientation.z = 0.5
    msg.pose.pose.orientation.w = 0.75
    msg.pose.covariance[0] = 0.01
    msg.twist.twist.linear.x = 0.3
    msg.twist.twist.angular.z = -1e-07
    return msg


def test_odometry_yaml_matches_ros2_echo_layout():
    lines = message_to_yaml(_odometry()).splitlines()
    head = [
        "header:",
        "  stamp:",
        "    sec: 12",
        "    nanosec: 500000000",
        "  frame_id: map",
        "child_frame_id: robot1/base_link",
        "pose:",
        "  pose:",
        "    position:",
        "      x: 1.5",
        "      y: -2.25",
        "      z: 0.0",
        "    orientation:",
        "      x: 0.0",
        "      y: 0.0",
        "      z: 0.5",
        "      w: 0.75",
        "  covariance:",
        "  - 0.01",
    ]
    assert lines[: len(head)] == head
    # 36 covariance entries, then the twist.
    cov_end = len(head) - 1 + 36
    assert lines[len(head): cov_end] == ["  - 0.0"] * 35
    assert lines[cov_end: cov_end + 12] == [
        "twist:",
        "  twist:",
        "    linear:",
        "      x: 0.3",
        "      y: 0.0",
        "      z: 0.0",
        "    angular:",
        "      x: 0.0",
        "      y: 0.0",
        "      z: -1.0e-07",
        "  covariance:",
        "  - 0.0",
    ]
    assert len(lines) == cov_end + 11 + 36


def test_wheel_velocities_yaml_exact():
    from mrnav_msgs.msg import WheelVelocities

    msg = WheelVelocities(left=0.25, right=-1.0)
    msg.header.stamp.sec = 3
    msg.header.frame_id = "robot2/base_link"
    assert message_to_yaml(msg) == (
        "header:\n"
        "  stamp:\n"
        "    sec: 3\n"
        "    nanosec: 0\n"
        "  frame_id: robot2/base_link\n"
        "left: 0.25\n"
        "right: -1.0\n"
    )


def _sim_status():
    from mrnav_msgs.msg import SimStatus

    return SimStatus(
        step=42,
        sample_time=0.1,
        mode="lockstep",
        running=True,
        robot_names=["robot1", "robot 2", "yes"],
        missed_deadlines=[0, 3, 1],
        saturated_steps=[],
        rejected_commands=[7, 0, 0],
        watchdog_stopped=[False, True, False],
    )


def test_sim_status_arrays_strings_and_empty_values():
    assert message_to_yaml(_sim_status()) == (
        "header:\n"
        "  stamp:\n"
        "    sec: 0\n"
        "    nanosec: 0\n"
        "  frame_id: ''\n"
        "step: 42\n"
        "sample_time: 0.1\n"
        "mode: lockstep\n"
        "running: true\n"
        "robot_names:\n"
        "- robot1\n"
        "- robot 2\n"
        "- 'yes'\n"
        "missed_deadlines:\n"
        "- 0\n"
        "- 3\n"
        "- 1\n"
        "saturated_steps: []\n"
        "rejected_commands:\n"
        "- 7\n"
        "- 0\n"
        "- 0\n"
        "watchdog_stopped:\n"
        "- false\n"
        "- true\n"
        "- false\n"
    )


def test_truncation_summaries_flow_style_and_fields():
    status = _sim_status()
    status.mode = "x" * 10
    d = message_to_dict(status, truncate_length=2)
    assert d["mode"] == "xx..."
    assert d["robot_names"] == ["ro...", "ro...", "..."]  # 2 items kept, each cut to 2
    assert d["saturated_steps"] == []
    short = message_to_dict(status, no_arr=True, no_str=True)
    assert short["robot_names"] == "<sequence type: string, length: 3>"
    assert short["mode"] == "<string length: <10>>"
    odom = message_to_dict(_odometry(), no_arr=True)
    assert odom["pose"]["covariance"] == "<array type: double[36]>"
    assert isinstance(odom["pose"]["covariance"], str)
    assert type(message_to_dict(_odometry())["pose"]["covariance"][0]) is float  # numpy -> Python
    flow = message_to_yaml(status, no_arr=True, flow_style=True)
    assert flow.startswith("{header: {stamp: {sec: 0, nanosec: 0}, frame_id: ''}, step: 42,")
    assert get_field(_odometry(), "pose.pose.position.y") == -2.25
    assert value_to_yaml(get_field(_odometry(), "pose.pose.position")) == "x: 1.5\ny: -2.25\nz: 0.0\n"
    assert value_to_yaml(0.5) == "0.5\n"
    with pytest.raises(ValueError, match="'positon' is not a field of pose.pose"):
        get_field(_odometry(), "pose.pose.positon")


def test_path_with_poses_formats_nested_message_lists():
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg

    path = PathMsg()
    path.header.frame_id = "map"
    for k in range(3):
        pose = PoseStamped()
        pose.header.stamp.sec = k
        pose.pose.position.x = float(k)
        path.poses.append(pose)
    lines = message_to_yaml(path).splitlines()
    assert lines[5:9] == ["poses:", "- header:", "    stamp:", "      sec: 0"]
    assert sum(1 for line in lines if line.startswith("- header:")) == 3
    assert "      x: 2.0" in lines


# --------------------------------------------------------------------------- pure: hz, QoS, types


def test_rate_meter_reports_like_ros2_hz():
    meter = RateMeter(window=100)
    assert meter.report() is None
    t0, dt = 100.0, 0.0625  # 16 Hz; binary-exact times, so the 1 s cadence is exact
    reports = []
    for k in range(50):
        meter.add(t0 + dt * k)
        stats = meter.report()
        if stats is not None:
            reports.append((k, stats))
    # k=1 only sets the reference time; then one report per second of messages: k=17, 33, 49.
    assert [k for k, _ in reports] == [17, 33, 49]
    last = reports[-1][1]
    assert last.rate == pytest.approx(16.0)
    assert last.min_delta == pytest.approx(dt) and last.max_delta == pytest.approx(dt)
    assert last.std_dev == pytest.approx(0.0, abs=1e-9)
    assert last.window == 49
    text = last.format()
    assert text.splitlines()[0] == "average rate: 16.000"
    assert text.splitlines()[1] == "\tmin: 0.062s max: 0.062s std dev: 0.00000s window: 49"


def test_rate_meter_window_statistics_and_reset():
    meter = RateMeter(window=2)
    for t in (0.0, 0.1, 0.4, 0.5):  # intervals 0.1, 0.3, 0.1 -> window keeps the last two
        meter.add(t)
    stats = meter.stats()
    assert stats.window == 2
    assert stats.rate == pytest.approx(1.0 / 0.2)
    assert stats.std_dev == pytest.approx(0.1)
    meter.add(0.2)  # clock went backwards: window restarts
    assert meter.stats() is None
    with pytest.raises(ValueError):
        RateMeter(window=0)


def test_choose_qos_follows_publishers():
    assert choose_qos_settings([]) == (True, False)
    assert choose_qos_settings([(True, True)]) == (True, True)  # latched
    assert choose_qos_settings([(True, True), (True, False)]) == (True, False)
    assert choose_qos_settings([(False, False)]) == (False, False)  # /clock
    assert choose_qos_settings([(True, False), (False, True)]) == (False, False)


def test_import_message_class():
    from nav_msgs.msg import Odometry

    assert import_message_class("nav_msgs/msg/Odometry") is Odometry
    assert import_message_class("nav_msgs/Odometry") is Odometry
    with pytest.raises(InspectError, match="not installed"):
        import_message_class("no_such_pkg_xyz/msg/Thing")
    with pytest.raises(InspectError, match="has no message 'Nope'"):
        import_message_class("nav_msgs/msg/Nope")
    with pytest.raises(InspectError, match="invalid message type"):
        import_message_class("Odometry")


def test_parser_contract_and_stdlib_inspect_untouched():
    args = build_parser().parse_args(["topic", "echo", "/a", "--once", "--timeout", "2"])
    assert (args.verb, args.topic, args.once, args.timeout) == ("echo", "/a", True, 2.0)
    args = build_parser().parse_args(["topic", "hz", "/a", "--window", "5", "--count", "3"])
    assert (args.window, args.count) == (5, 3)
    assert build_parser().parse_args(["topic", "list", "-t"]).show_types
    import inspect as stdlib_inspect

    assert hasattr(stdlib_inspect, "signature") and not hasattr(stdlib_inspect, "RateMeter")


# --------------------------------------------------------------------------- process tests


@pytest.fixture
def graph(rclpy_context):
    """Publishers on the private domain: latched Path, 20 Hz String and Odometry, best-effort Clock."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from mrnav_sim.ros.topics import LATCHED, STREAM

    node = Node("inspect_test_publisher", context=rclpy_context)
    plan_pub = node.create_publisher(PathMsg, PLAN, LATCHED)
    chatter_pub = node.create_publisher(String, CHATTER, STREAM)
    odom_pub = node.create_publisher(Odometry, ODOM, STREAM)
    clock_pub = node.create_publisher(Clock, BEST_EFFORT, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))

    path = PathMsg()
    path.header.frame_id = "map"
    for k in range(3):
        pose = PoseStamped()
        pose.header.frame_id = "map"
        pose.header.stamp.sec = k
        pose.pose.position.x = 0.5 * k
        pose.pose.orientation.w = 1.0
        path.poses.append(pose)
    plan_pub.publish(path)  # once: only a transient-local subscriber can still get it

    count = [0]

    def tick():
        count[0] += 1
        chatter_pub.publish(String(data=f"hello {count[0]}"))
        odom = _odometry()
        odom.header.stamp.sec = count[0]
        odom_pub.publish(odom)
        clock = Clock()
        clock.clock.sec = count[0]
        clock_pub.publish(clock)

    node.create_timer(0.05, tick)
    from std_srvs.srv import SetBool, Trigger

    calls = node.calls = []  # the service calls the tests make, in order

    def trigger(_request, response):
        calls.append("trigger")
        response.success, response.message = True, "triggered"
        return response

    def set_bool(request, response):
        calls.append(request.data)
        response.success, response.message = bool(request.data), f"data {request.data}"
        return response

    node.create_service(Trigger, SERVICE_TRIGGER, trigger)
    node.create_service(SetBool, SERVICE_SET_BOOL, set_bool)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node
    executor.shutdown(timeout_sec=2.0)
    node.destroy_node()
    thread.join(timeout=2.0)


def _inspect(python_exe, ros_env, *args, timeout=25.0):
    return subprocess.run(
        [python_exe, "-m", "mrnav_sim.inspect.cli", "topic", *args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_echo_latched_stream_and_best_effort_topics(graph, python_exe, ros_env):
    plan = _inspect(python_exe, ros_env, "echo", PLAN, "--once", "--timeout", "10", "--message-timeout", "10")
    assert plan.returncode == 0, plan.stderr
    lines = plan.stdout.splitlines()
    assert lines[-1] == "---" and lines.count("---") == 1
    assert "  frame_id: map" in lines and "poses:" in lines
    assert sum(1 for line in lines if line.startswith("- header:")) == 3
    assert "      x: 1.0" in lines  # third pose

    chat = _inspect(python_exe, ros_env, "echo", CHATTER, "--count", "3", "--timeout", "10", "--message-timeout", "10")
    assert chat.returncode == 0, chat.stderr
    assert chat.stdout.count("---\n") == 3
    assert re.match(r"data: hello \d+\n---\n", chat.stdout)

    odom = _inspect(python_exe, ros_env, "echo", ODOM, "--once", "--timeout", "10", "--message-timeout", "10")
    assert odom.returncode == 0, odom.stderr
    assert odom.stdout.startswith("header:\n  stamp:\n    sec: ")
    assert "child_frame_id: robot1/base_link\n" in odom.stdout
    assert "      y: -2.25\n" in odom.stdout

    # A reliable subscription would never match this best-effort publisher.
    clock = _inspect(python_exe, ros_env, "echo", BEST_EFFORT, "--once", "--field", "clock",
                     "--timeout", "10", "--message-timeout", "10")
    assert clock.returncode == 0, clock.stderr
    assert re.match(r"sec: \d+\nnanosec: 0\n---\n$", clock.stdout)


def test_list_hz_info(graph, python_exe, ros_env):
    wanted = {PLAN: "nav_msgs/msg/Path", CHATTER: "std_msgs/msg/String", ODOM: "nav_msgs/msg/Odometry"}
    deadline = time.monotonic() + 15.0
    while True:
        listing = _inspect(python_exe, ros_env, "list", "-t", "--spin-time", "0.5")
        assert listing.returncode == 0, listing.stderr
        assert f"ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']}" in listing.stderr
        seen = dict(re.findall(r"^(\S+) \[(.+)\]$", listing.stdout, flags=re.M))
        if all(seen.get(k) == v for k, v in wanted.items()) or time.monotonic() > deadline:
            break
    for name, type_name in wanted.items():
        assert seen.get(name) == type_name, listing.stdout

    hz = _inspect(python_exe, ros_env, "hz", CHATTER, "--count", "1", "--timeout", "10")
    assert hz.returncode == 0, hz.stderr
    match = re.search(r"^average rate: (\d+\.\d{3})$", hz.stdout, flags=re.M)
    # The publisher's timer runs at 20 Hz. Load makes receipts rarer, or bunches them (a starved subscriber
    # takes a few at once): the bounds allow for both and still catch a wrong unit or scale.
    assert match and 2.0 < float(match.group(1)) < 60.0, hz.stdout
    assert re.search(r"^\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+$", hz.stdout, re.M)

    info = _inspect(python_exe, ros_env, "info", PLAN, "--timeout", "10")
    assert info.returncode == 0, info.stderr
    assert info.stdout.splitlines()[:2] == ["Type: nav_msgs/msg/Path", "Publisher count: 1"]
    assert info.stdout.splitlines()[2].startswith("Subscription count: ")
    verbose = _inspect(python_exe, ros_env, "info", PLAN, "-v", "--timeout", "10")
    assert "Durability: TRANSIENT_LOCAL" in verbose.stdout and "Node name: inspect_test_publisher" in verbose.stdout


def test_unknown_topic_and_bad_field_exit_1(graph, python_exe, ros_env):
    missing = _inspect(python_exe, ros_env, "echo", f"{PREFIX}/does_not_exist", "--once", "--timeout", "1")
    assert missing.returncode == 1
    assert "does not appear on the graph" in missing.stderr and "Traceback" not in missing.stderr
    assert missing.stdout == ""
    # a misspelt name, given the time to discover the graph (a second may not be): the name it likely meant, and
    # the graph is there
    typo = _inspect(python_exe, ros_env, "echo", CHATTER[:-1], "--once", "--timeout", "5")
    assert typo.returncode == 1 and f"did you mean '{CHATTER}'?" in typo.stderr, typo.stderr
    assert "see `topic list`" in typo.stderr, typo.stderr
    bad = _inspect(python_exe, ros_env, "echo", CHATTER, "--field", "nope", "--timeout", "10")
    assert bad.returncode == 1
    assert "'nope' is not a field" in bad.stderr and "Traceback" not in bad.stderr


def _interrupt_once(proc: subprocess.Popen, ready, why) -> int:
    """Wait for ``ready()`` (AssertionError with ``why`` when it is False), then SIGINT the process; its exit code
    (it is killed if it does not end within 10 s, or if the wait failed)."""
    try:
        assert ready(), "".join(why) if isinstance(why, list) else why
        proc.send_signal(signal.SIGINT)
        return proc.wait(timeout=10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_sigint_ends_echo_cleanly(graph, python_exe, ros_env):
    proc = subprocess.Popen(
        [python_exe, "-m", "mrnav_sim.inspect.cli", "topic", "echo", CHATTER, "--timeout", "10"],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    got_message = threading.Event()

    def watch():
        for line in proc.stdout:
            if line == "---\n":
                got_message.set()

    reader = threading.Thread(target=watch, daemon=True)
    reader.start()
    rc = _interrupt_once(proc, lambda: got_message.wait(timeout=20.0), "no message echoed")
    assert rc == 0
    assert "Traceback" not in proc.stderr.read()


def test_hz_of_a_latched_topic_says_why_it_prints_no_rate(graph, python_exe, ros_env):
    """ros2 topic hz prints nothing for a topic published once; ours says why on stderr, and still exits cleanly."""
    proc = subprocess.Popen(
        [python_exe, "-m", "mrnav_sim.inspect.cli", "topic", "hz", PLAN, "--timeout", "10"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    noted, err = threading.Event(), []

    def watch():
        for line in proc.stderr:
            err.append(line)
            if line.startswith("note: "):
                noted.set()

    reader = threading.Thread(target=watch, daemon=True)
    reader.start()
    rc = _interrupt_once(proc, lambda: noted.wait(timeout=40.0), err)
    reader.join(timeout=5.0)
    note = next(line for line in err if line.startswith("note: "))
    assert f"on '{PLAN}' in 5 s, so no rate yet" in note and "latched" in note, note
    assert note.startswith(("note: one message", "note: no message")), note
    assert rc == 0 and proc.stdout.read() == ""
    assert not any("Traceback" in line for line in err)


def test_runs_as_plain_file_without_shadowing_stdlib(python_exe, ros_env):
    import mrnav_sim.inspect.cli as module

    out = subprocess.run(
        [python_exe, str(Path(module.__file__)), "topic", "list", "--help"],
        env=ros_env, capture_output=True, text=True, timeout=30,
    )
    assert out.returncode == 0, out.stderr
    assert "--show-types" in out.stdout
    assert sys.modules["inspect"].__file__ != module.__file__


def test_settle_waits_until_the_set_is_still_for_the_quiet_time():
    from mrnav_sim.inspect.cli import Settle

    s = Settle(quiet=1.0)
    assert not s.update({"/a"}, 0.0)
    assert not s.update({"/a", "/b"}, 0.75)  # grew: the quiet time starts again
    assert not s.update({"/a", "/b"}, 1.5)
    assert s.update({"/a", "/b"}, 2.0)
    assert not s.update({"/a", "/b", "/c"}, 2.25)



def test_a_list_of_the_tools_own_topics_alone_never_settles():
    """Before any other node is seen the set (``/parameter_events`` of the tool itself) stays still but is no graph:
    the quiet time starts only once another node shows."""
    from mrnav_sim.inspect.cli import Settle

    s = Settle(quiet=1.0)
    for now in (0.0, 1.0, 2.5, 4.0):
        assert not s.update({"/parameter_events"}, now, ready=False)
    assert not s.update({"/parameter_events", "/robot1/odom"}, 4.5, ready=True)
    assert s.update({"/parameter_events", "/robot1/odom"}, 5.5, ready=True)


def test_list_names_the_domain_and_says_when_none_is_set():
    from mrnav_sim.inspect.cli import domain_note

    assert "ROS_DOMAIN_ID=37 (discovery range LOCALHOST)" in domain_note(
        {"ROS_DOMAIN_ID": "37", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    note = domain_note({})
    assert "ROS_DOMAIN_ID is not set" in note and "domain 0" in note and "export ROS_DOMAIN_ID=N" in note


@pytest.mark.parametrize("domain", ["abc", "-1", "300"])
def test_a_ros_domain_id_that_is_no_domain_exits_2_with_a_message(domain, monkeypatch, capsys):
    # rclpy raised a traceback for 'abc'; Fast DDS printed port errors for 300
    from mrnav_sim.inspect.cli import main

    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    assert main(["topic", "list"]) == 2
    assert f"ROS_DOMAIN_ID={domain}: must be an integer in 0..232" in capsys.readouterr().err


def _service(python_exe, ros_env, *args):
    return subprocess.run([python_exe, "-m", "mrnav_sim.inspect.cli", "service", *args], env=ros_env,
                          capture_output=True, text=True, timeout=25.0)


def test_service_list_and_call_of_std_srvs_services(graph, python_exe, ros_env):
    """``service call``: a Trigger without argument, a SetBool with true or false (exit 1 when it answers
    success: false), the graph's services listed; a missing service, a bad argument and a type it cannot call
    exit 1 with a message, and nothing is called for them."""
    # the default --spin-time (1 s): the list waits for discovery to settle, as topic list does, and names the domain
    listing = _service(python_exe, ros_env, "list", "-t")
    assert f"{SERVICE_TRIGGER} [std_srvs/srv/Trigger]" in listing.stdout.splitlines(), listing.stdout
    assert f"{SERVICE_SET_BOOL} [std_srvs/srv/SetBool]" in listing.stdout.splitlines(), listing.stdout
    assert f"note: services of ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']}" in listing.stderr, listing.stderr
    assert not any(ln.startswith("/_mrnav_topic_") for ln in listing.stdout.splitlines()), listing.stdout
    done = _service(python_exe, ros_env, "call", SERVICE_TRIGGER)
    assert done.returncode == 0 and "success=True, message='triggered'" in done.stdout, done.stdout + done.stderr
    on = _service(python_exe, ros_env, "call", SERVICE_SET_BOOL, "true")
    assert on.returncode == 0 and "message='data True'" in on.stdout, on.stdout + on.stderr
    off = _service(python_exe, ros_env, "call", SERVICE_SET_BOOL, "false")
    assert off.returncode == 1 and "success=False" in off.stdout, off.stdout + off.stderr
    for args, said in (((SERVICE_SET_BOOL, "maybe"), "takes true or false, got 'maybe'"),
                       ((SERVICE_TRIGGER, "true"), "takes no argument"),
                       ((f"{PREFIX}/nope", "--timeout", "1"), "does not appear on the graph"),
                       (("/inspect_test_publisher/get_parameters",), "calls std_srvs/srv/Trigger")):
        bad = _service(python_exe, ros_env, "call", *args)
        assert bad.returncode == 1 and said in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
    assert graph.calls == ["trigger", True, False]


def test_node_list_shows_the_graphs_nodes_not_its_own(graph, python_exe, ros_env):
    done = subprocess.run([python_exe, "-m", "mrnav_sim.inspect.cli", "node", "list"], env=ros_env,
                          capture_output=True, text=True, timeout=40.0)
    assert done.returncode == 0, done.stderr
    assert "/inspect_test_publisher" in done.stdout.splitlines(), done.stdout
    assert not any(ln.startswith("/_mrnav_topic_") for ln in done.stdout.splitlines()), done.stdout
    assert "note: nodes of ROS_DOMAIN_ID=" in done.stderr
    count = subprocess.run([python_exe, "-m", "mrnav_sim.inspect.cli", "node", "list", "-c"], env=ros_env,
                           capture_output=True, text=True, timeout=40.0)
    assert count.returncode == 0 and int(count.stdout) == len(done.stdout.splitlines()), count.stdout
