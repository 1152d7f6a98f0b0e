"""The real upstream ``ros2`` command line against a running mrnav graph: topics, types, messages, rates, nodes.

The graph is the launcher's (``bringup --serve --no-bag``: mission run, then serving goals with
the robots parked, its action servers up) on this module's own ROS domain. The ``ros2`` daemon this module starts
on that domain is stopped at the end. Needs the ros2 CLI (``../shared/ros2-tools``, installed by
``make setup``); without it every test here is skipped with a message saying how to get it.
"""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from conftest import REPO

ROS2 = Path(sys.prefix) / "bin" / "ros2"
if not ROS2.exists():
    pytest.skip("the ros2 CLI is not installed: put the ros2-tools wheelhouse at ../shared/ros2-tools (or name it "
                "with MRNAV_ROS2_TOOLS=DIR) and run make setup", allow_module_level=True)

HANG_GUARD = 240.0  # [s] only bounds a hang
CLI_GUARD = 90.0  # [s] one ros2 command, on a loaded machine
ROBOTS = ("robot1", "robot2", "robot3")
CUSTOM = ("ControllerStatus", "FleetStep", "SimStatus", "TrackingError", "WheelVelocities", "OdometryBatch",
          "WheelVelocitiesBatch", "FleetStepBatch", "TrackingErrorBatch")
TOPICS = {  # README "The graph": topic -> (type, text its echo must contain)
    "/clock": ("rosgraph_msgs/msg/Clock", "clock:"),
    "/mrnav/obstacles": ("visualization_msgs/msg/MarkerArray", "markers: '<sequence type: visualization_msgs/msg/Marker, length: "),
    "/mrnav/sim_status": ("mrnav_msgs/msg/SimStatus", "mode: "),
    "/mrnav/fleet_step": ("mrnav_msgs/msg/FleetStep", "robot_names:"),
    **{k: v for r in ROBOTS for k, v in {
        f"/{r}/plan": ("nav_msgs/msg/Path", "frame_id: map"),
        f"/{r}/odom": ("nav_msgs/msg/Odometry", f"child_frame_id: {r}/base_link"),
        f"/{r}/wheel_cmd": ("mrnav_msgs/msg/WheelVelocities", "right:"),
        f"/{r}/tracking_error": ("mrnav_msgs/msg/TrackingError", "ex_map:"),
        f"/{r}/controller_status": ("mrnav_msgs/msg/ControllerStatus", "state: 4"),  # GOAL_REACHED, parked
    }.items()},
}
NODES = {"/planner_node", "/sim_node", "/mrnav_bringup", *(f"/{r}/controller" for r in ROBOTS)}


@pytest.fixture(scope="module")
def graph(tmp_path_factory, python_exe):
    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    domain = pick_domain_id()
    env = ros_environment(domain)
    env["AMENT_PREFIX_PATH"] = sys.prefix  # ros2 interface reads the ament index
    env["ROS_LOG_DIR"] = str(tmp_path_factory.mktemp("roslog"))
    out = tmp_path_factory.mktemp("cli") / "run"
    log = out.parent / "launcher.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(domain),
                                 "--no-plots", "--no-bag", "--serve"], env=env, stdout=fh, stderr=subprocess.STDOUT,
                                cwd=REPO)
    daemon_started = False
    try:
        deadline = time.monotonic() + HANG_GUARD
        while "mission over" not in log.read_text():
            assert proc.poll() is None, log.read_text()
            assert time.monotonic() < deadline, "hang: the mission did not end"
            time.sleep(0.2)  # polling a file for a condition, not a fixed wait
        _start_daemon(env)
        daemon_started = True
        yield env, out, proc
    finally:
        if daemon_started:
            subprocess.run([str(ROS2), "daemon", "stop"], env=env, capture_output=True, timeout=CLI_GUARD)
        interrupt(proc, 60)


def _start_daemon(env: dict, attempts: int = 3) -> None:
    """``ros2 daemon start``, tried again when it fails: it waits only 10 s for the daemon it spawns (upstream's
    fixed timeout), which a loaded machine can exceed; the daemon then often comes up anyway ("already running")."""
    for attempt in range(attempts):
        done = subprocess.run([str(ROS2), "daemon", "start"], env=env, capture_output=True, text=True,
                              timeout=CLI_GUARD)
        if done.returncode == 0:
            return
    raise AssertionError(f"ros2 daemon start failed {attempts} times: {done.stdout}{done.stderr}")


def interrupt(proc: subprocess.Popen, timeout: float) -> None:
    """SIGINT ``proc`` (Ctrl-C), wait up to ``timeout`` s, kill it after that."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def ros2(env, *args, timeout=CLI_GUARD) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=timeout)


def _until(what, fetch, done, timeout=CLI_GUARD):
    """Repeat ``fetch()`` until ``done(result)``: discovery by the daemon trickles in."""
    deadline = time.monotonic() + timeout
    while True:
        result = fetch()
        if done(result):
            return result
        assert time.monotonic() < deadline, f"hang waiting for {what}: last output {result}"


def test_no_bag_leaves_no_bag(graph):
    _, out, _ = graph
    assert (out / "nodes.json").exists() and not (out / "bag").exists()


def test_topic_list_shows_every_documented_topic_with_its_type(graph):
    env, _, _ = graph
    wanted = {f"{name} [{ty}]" for name, (ty, _) in TOPICS.items()}
    result = _until("every topic in ros2 topic list -t", lambda: ros2(env, "topic", "list", "-t"),
                    lambda r: r.returncode == 0 and wanted <= set(r.stdout.splitlines()))
    assert result.returncode == 0


def test_topic_echo_once_decodes_a_message_of_every_topic(graph):
    env, _, _ = graph
    # All at once: one ros2 process per topic. The subscriber comes late for the latched topics (plans,
    # obstacles, status), which must still deliver their last message.
    # Every type once (robot1's topics), and every robot's plan.
    echoed = {n: v for n, v in TOPICS.items() if not n.startswith(("/robot2/", "/robot3/")) or n.endswith("/plan")}
    procs = {name: subprocess.Popen([str(ROS2), "topic", "echo", "--once", "--no-arr", name, ty], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for name, (ty, _) in echoed.items()}
    failures = []
    for name, p in procs.items():
        try:
            stdout, stderr = p.communicate(timeout=CLI_GUARD)
        except subprocess.TimeoutExpired:
            p.kill()
            stdout, stderr = p.communicate()
        if p.returncode != 0 or TOPICS[name][1] not in stdout:
            failures.append(f"{name}: rc {p.returncode}, stdout {stdout[:300]!r}, stderr {stderr[-300:]!r}")
    assert not failures, "\n".join(failures)


def test_topic_hz_sees_odometry_at_10_hz_of_simulated_time(graph):
    env, _, _ = graph
    p = subprocess.Popen([str(ROS2), "topic", "hz", "-s", "--window", "20", "/robot1/odom"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rates = []
    try:
        deadline = time.monotonic() + CLI_GUARD
        while len(rates) < 3 and time.monotonic() < deadline:
            line = p.stdout.readline()
            if not line:
                break
            m = re.search(r"average rate: ([0-9.]+)", line)
            if m:
                rates.append(float(m.group(1)))
    finally:
        interrupt(p, 30)
    assert len(rates) == 3, rates
    # One odometry sample per step of T = 0.1 s of simulated time, whatever the wall-clock pace.
    assert rates[-1] == pytest.approx(10.0, rel=0.1)


def test_node_list_shows_the_documented_nodes(graph):
    env, _, _ = graph
    result = _until("the nodes in ros2 node list", lambda: ros2(env, "node", "list"),
                    lambda r: r.returncode == 0 and NODES <= set(r.stdout.split()))
    assert "/mrnav_recorder" not in result.stdout.split()  # --no-bag: no recorder


def test_param_get_reads_a_documented_parameter(graph):
    env, _, _ = graph
    result = ros2(env, "param", "get", "/sim_node", "command_deadline")
    assert result.returncode == 0, result.stderr
    # (Fast DDS may print shared-memory port warnings on stdout of a busy machine: look for the line.)
    assert "Double value is: 0.5" in result.stdout.splitlines()  # config/sim.yaml
    result = ros2(env, "param", "get", "/robot2/controller", "robot_name")
    assert result.returncode == 0 and "String value is: robot2" in result.stdout.splitlines(), result.stdout


def test_interface_show_shows_every_mrnav_msgs_type(graph):
    env, _, _ = graph
    listed = ros2(env, "interface", "package", "mrnav_msgs")
    assert listed.returncode == 0, listed.stderr
    assert set(listed.stdout.split()) == {f"mrnav_msgs/msg/{t}" for t in CUSTOM} | {"mrnav_msgs/action/NavigateToPose"}
    action = ros2(env, "interface", "show", "mrnav_msgs/action/NavigateToPose")
    assert action.returncode == 0, action.stderr
    for field in ("geometry_msgs/PoseStamped pose", "uint8 code", "string reason", "float64 distance_remaining",
                  "float64 estimated_time_remaining", "geometry_msgs/PoseStamped current_pose"):
        assert field in action.stdout, (field, action.stdout)
    served = ros2(env, "action", "list", "-t")
    assert served.returncode == 0, served.stderr
    for robot in ("robot1", "robot2", "robot3"):
        assert f"/{robot}/navigate_to_pose [mrnav_msgs/action/NavigateToPose]" in served.stdout, served.stdout
    for t in CUSTOM:
        shown = ros2(env, "interface", "show", f"mrnav_msgs/msg/{t}")
        source = (REPO / "src" / "mrnav_msgs" / "msg" / f"{t}.msg").read_text()
        assert shown.returncode == 0, shown.stderr
        # Every field line of the .msg file, as the CLI prints it (comments and constants included).
        fields = [ln.split("#")[0].strip() for ln in source.splitlines() if ln.split("#")[0].strip()]
        assert all(f.split()[-1] in shown.stdout for f in fields), (t, shown.stdout)
        assert "std_msgs/Header header" in shown.stdout


def test_ros2_pkg_and_run_find_the_packages_in_the_ament_index():
    """``make setup`` registers the Python packages as colcon would (``tools/ament_register.py``): ``ros2 pkg``
    lists them with their executables, ``ros2 run`` starts one, ``ros2 launch mrnav_sim`` shows the launch file."""
    from importlib.metadata import distribution

    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    env = ros_environment(pick_domain_id())
    env["AMENT_PREFIX_PATH"] = sys.prefix
    listed = ros2(env, "pkg", "list")
    assert listed.returncode == 0, listed.stderr
    for package in ("mrnav_sim", "mrnav_planner", "mrnav_controller", "mrnav_msgs"):
        assert package in listed.stdout.split(), listed.stdout
    for package in ("mrnav_sim", "mrnav_planner", "mrnav_controller"):
        scripts = sorted(ep.name for ep in distribution(package).entry_points if ep.group == "console_scripts")
        shown = ros2(env, "pkg", "executables", package)
        assert shown.returncode == 0, shown.stderr
        assert sorted(shown.stdout.splitlines()) == [f"{package} {name}" for name in scripts], shown.stdout
        xml = ros2(env, "pkg", "xml", package, "--tag", "name")
        assert xml.returncode == 0 and xml.stdout.strip() == package, xml.stdout + xml.stderr
    ran = ros2(env, "run", "mrnav_planner", "mrnav-goal", "--help")
    assert ran.returncode == 0 and "--robot ROBOT" in ran.stdout, ran.stdout + ran.stderr
    args = ros2(env, "launch", "mrnav_sim", "mission.launch.py", "--show-args")
    assert args.returncode == 0, args.stderr
    assert all(f"'{name}':" in args.stdout for name in ("scenario", "out", "seed", "realtime", "controller")), args.stdout


def test_ros2_launch_refuses_bad_arguments_in_their_own_terms(tmp_path):
    """``ros2 launch launch/mission.launch.py controller:=foo seed:=-1``: exit 1 with every bad argument said in its
    ``name:=`` form, not the launcher's command-line usage; nothing started."""
    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    env = ros_environment(pick_domain_id())
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    (tmp_path / "afile").write_text("")
    done = ros2(env, "launch", str(REPO / "launch" / "mission.launch.py"), "controller:=foo", "seed:=-1",
                "realtime:=maybe", f"scenario:={tmp_path / 'none.yaml'}", f"out:={tmp_path / 'afile' / 'run'}",
                "scenaro:=x.yaml")
    text = done.stdout + done.stderr
    assert done.returncode == 1, text
    for said in ("seed:=-1: must be an integer >= 0", "realtime:=maybe: must be true or false",
                 "controller:=foo: must be one of mernn, kanayama, feedforward",
                 f"scenario:={tmp_path / 'none.yaml'}: file not found", "afile is a file, not a folder",
                 "scenaro:=x.yaml: not an argument of mission.launch.py"):
        assert said in text, text
    assert "usage:" not in text and "process started" not in text


def test_ros2_launch_ends_with_exit_1_when_a_node_fails(tmp_path):
    """The planner exits 3 for a goal boxed in by obstacles: the launch ends with exit 1, naming it (the simulator,
    controller and start gate ran on, waiting, until Ctrl-C)."""
    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    env = ros_environment(pick_domain_id())
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    scenario = tmp_path / "enclosed.yaml"
    scenario.write_text(yaml.safe_dump({
        "name": "enclosed", "workspace": {"xmin": 0, "ymin": 0, "xmax": 7, "ymax": 7},
        "robots": [{"name": "robot1", "start": [1, 1], "goal": [5, 5]}],
        "obstacles": [{"type": "rectangle", "min": lo, "max": hi} for lo, hi in
                      (([4.0, 4.0], [6.0, 4.3]), ([4.0, 5.7], [6.0, 6.0]), ([4.0, 4.0], [4.3, 6.0]),
                       ([5.7, 4.0], [6.0, 6.0]))]}))
    done = ros2(env, "launch", str(REPO / "launch" / "mission.launch.py"), f"scenario:={scenario}",
                f"out:={tmp_path / 'run'}")
    text = done.stdout + done.stderr
    assert done.returncode == 1, text
    assert "no path for robot robot1" in text and "planner-1 exited with code 3" in text, text


def test_ros2_launch_with_exit_when_done_stops_the_graph_and_exits_0_once_every_robot_arrived(tmp_path):
    """``exit_when_done:=true`` (for scripts): the paper mission runs, the start gate sees every robot arrive, the launch
    stops every node (each ends cleanly) and exits 0; without it the graph stays up (the other tests here)."""
    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    env = ros_environment(pick_domain_id())
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    done = ros2(env, "launch", str(REPO / "launch" / "mission.launch.py"), "exit_when_done:=true",
                f"out:={tmp_path / 'run'}", timeout=HANG_GUARD)
    text = done.stdout + done.stderr
    assert done.returncode == 0, text
    assert "every robot reached its goal" in text, text
    assert text.count("process has finished cleanly") == len(ROBOTS) + 3, text  # planner, sim, gate, controllers
    assert (tmp_path / "run" / "plan.json").is_file()
    bad = ros2(env, "launch", str(REPO / "launch" / "mission.launch.py"), "exit_when_done:=soon",
               f"out:={tmp_path / 'run2'}")
    assert bad.returncode == 1 and "exit_when_done:=soon: must be true or false" in bad.stdout + bad.stderr


def test_sigterm_to_ros2_launch_leaves_no_node_running(tmp_path):
    """Upstream ``ros2 launch`` exits at once on SIGTERM and leaves its processes running ("using SIGTERM can result
    in orphaned processes"); mission.launch.py's nodes end with it all the same (``mrnav_sim.launch.with_parent``)."""
    import psutil

    from mrnav_sim.ros.domain import pick_domain_id, ros_environment

    env = ros_environment(pick_domain_id())
    env["ROS_LOG_DIR"] = str(tmp_path / "roslog")
    env["AMENT_PREFIX_PATH"] = sys.prefix  # launched by package name, as ROS users do: the ament index finds it
    log = tmp_path / "launch.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([str(ROS2), "launch", "mrnav_sim", "mission.launch.py", f"out:={tmp_path / 'run'}"],
                                env=env, stdout=fh, stderr=subprocess.STDOUT)
    try:
        expected = len(ROBOTS) + 3  # planner, simulator, a controller per robot, the start gate
        end = time.monotonic() + HANG_GUARD
        while log.read_text().count("process started with pid") < expected and proc.poll() is None:
            assert time.monotonic() < end, "hang guard: the nodes did not start\n" + log.read_text()
            time.sleep(0.2)
        assert proc.poll() is None, log.read_text()
        nodes = psutil.Process(proc.pid).children(recursive=True)
        assert len(nodes) >= expected, nodes
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=CLI_GUARD)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()

    def alive(p) -> bool:
        try:
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    end = time.monotonic() + HANG_GUARD
    while any(alive(p) for p in nodes):
        if time.monotonic() > end:
            for p in nodes:
                if alive(p):
                    p.kill()
            pytest.fail("nodes left running after SIGTERM to ros2 launch: " + ", ".join(
                " ".join(p.cmdline()[2:4]) for p in nodes if alive(p)))
        time.sleep(0.2)
