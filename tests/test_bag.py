"""The rosbag2 of a run: read back independently with the rosbags reader, and re-made into results by the report.

One paper mission is run by the real launcher; the bag it leaves is checked with the ``rosbags``
library alone (its reader decodes from the definitions stored in the bag, none of mrnav's code
is used), then ``python -m mrnav_sim.report`` must re-make the launcher's metrics and CSVs from it.
"""
from __future__ import annotations

import json
import subprocess

import pytest
import yaml

from conftest import REPO

HANG_GUARD = 240.0  # [s] only bounds a hang
T = 0.1  # [s] sample time of the paper scenario
ROBOTS = ("robot1", "robot2", "robot3")
DOCUMENTED = {  # README "The graph": topic -> type
    "/clock": "rosgraph_msgs/msg/Clock", "/mrnav/obstacles": "visualization_msgs/msg/MarkerArray",
    "/mrnav/sim_status": "mrnav_msgs/msg/SimStatus", "/mrnav/fleet_step": "mrnav_msgs/msg/FleetStep",
    "/mrnav/planner_progress": "std_msgs/msg/String",
    **{f"/{r}/{t}": ty for r in ROBOTS for t, ty in (
        ("plan", "nav_msgs/msg/Path"), ("odom", "nav_msgs/msg/Odometry"), ("ground_truth", "nav_msgs/msg/Odometry"),
        ("wheel_cmd", "mrnav_msgs/msg/WheelVelocities"), ("tracking_error", "mrnav_msgs/msg/TrackingError"),
        ("controller_status", "mrnav_msgs/msg/ControllerStatus"))},
}


@pytest.fixture(scope="module")
def bag_run(tmp_path_factory, python_exe, ros_env, ros_domain_id):
    out = tmp_path_factory.mktemp("bagrun") / "run"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id",
                           str(ros_domain_id), "--no-plots", "--quiet"], env=ros_env, cwd=REPO,
                          capture_output=True, text=True, timeout=HANG_GUARD)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out, proc.stdout


def _stamp(msg_time) -> float:
    return msg_time.sec + 1e-9 * msg_time.nanosec


def test_bag_is_mcap_with_every_topic_and_its_definition(bag_run):
    from rosbags.highlevel import AnyReader

    out, stdout = bag_run
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy"  # as rosbag2 on Jazzy writes it (the rosbags library writes 'rosbags')
    assert [f for f in meta["relative_file_paths"] if f.endswith(".mcap")]
    assert "bag/" in stdout
    # What `ros2 bag info` shows: the first message's receive time (wall clock of this run) and a duration
    # that covers the run's messages, not the writer's empty defaults (INT64_MAX, 0).
    start_ns, duration_ns = meta["starting_time"]["nanoseconds_since_epoch"], meta["duration"]["nanoseconds"]
    written_ns = (out / "bag" / "metadata.yaml").stat().st_mtime_ns
    assert written_ns - 600 * 10 ** 9 < start_ns < written_ns
    assert duration_ns > 0 and start_ns + duration_ns <= written_ns
    with AnyReader([out / "bag"]) as reader:  # no default type store: definitions come from the bag
        assert (reader.start_time, reader.end_time - 1) == (start_ns, start_ns + duration_ns)
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, msgtype in DOCUMENTED.items():
            assert types.get(topic) == msgtype, topic
        assert "/parameter_events" not in types
        # the planner's action topics too (rosidl implies the feedback type from the .action file)
        for r in ROBOTS:
            assert types.get(f"/{r}/navigate_to_pose/_action/feedback") == \
                "mrnav_msgs/action/NavigateToPose_FeedbackMessage", types
            assert types.get(f"/{r}/navigate_to_pose/_action/status") == "action_msgs/msg/GoalStatusArray"
        assert "not recorded" not in stdout, stdout
        for conn in reader.connections:
            if conn.msgtype.startswith("mrnav_msgs/"):
                # The full definition travels with the bag, nested types included.
                assert "MSG: std_msgs/Header" in conn.msgdef.data and "MSG: builtin_interfaces/Time" in conn.msgdef.data
        latched = {c.topic: c.ext.offered_qos_profiles[0].durability.name for c in reader.connections}
        assert latched["/robot1/plan"] == "TRANSIENT_LOCAL" and latched["/robot1/odom"] == "VOLATILE"


def test_bag_message_counts_match_the_steps_and_the_clock_is_monotonic(bag_run):
    from rosbags.highlevel import AnyReader

    out, _ = bag_run
    rows = {r: len((out / f"{r}.csv").read_text().splitlines()) - 1 for r in ROBOTS}
    with AnyReader([out / "bag"]) as reader:
        conns = {c.topic: c for c in reader.connections}

        def decoded(topic):
            conn = conns[topic]
            return [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages(connections=[conn])]

        steps = [int(m.step) for m in decoded("/mrnav/fleet_step")]
        assert steps == list(range(len(steps))), "every step recorded once, in order"
        assert len(steps) >= max(rows.values()) > 100
        for r in ROBOTS:
            assert len(decoded(f"/{r}/plan")) == 1
            odom = [_stamp(m.header.stamp) for m in decoded(f"/{r}/odom")]
            # An odometry sample for every step, none lost (a sample is sent again when the answer is late, so
            # a stamp may repeat; the graph may have gone on a step or two past the last step record at the stop).
            odom_steps = sorted({round(t / T) for t in odom})
            assert odom_steps == list(range(len(odom_steps))) and len(odom_steps) >= len(steps)
            assert all(b >= a for a, b in zip(odom, odom[1:])), "odometry stamps go backwards"
            cmd_steps = sorted({round(_stamp(m.header.stamp) / T) for m in decoded(f"/{r}/wheel_cmd")})
            assert cmd_steps[:len(steps)] == steps, "a recorded step without its wheel command"
        clock = [_stamp(m.clock) for m in decoded("/clock")]
        assert all(b >= a for a, b in zip(clock, clock[1:])), "/clock goes backwards"
        assert clock[-1] >= (len(steps) - 1) * T - 1e-9
        assert len(decoded("/mrnav/obstacles")) == 1


def test_report_remakes_the_launchers_metrics_csvs_and_figures_from_the_bag(bag_run, python_exe, tmp_path):
    out, _ = bag_run
    report = tmp_path / "report"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(out), "--out", str(report)],
                          capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    launcher = json.loads((out / "metrics.json").read_text())
    remade = json.loads((report / "metrics.json").read_text())
    assert remade == launcher
    for r in ROBOTS:
        assert (report / f"{r}.csv").read_text() == (out / f"{r}.csv").read_text(), r
    for fig in ("fig07_plan.png", "fig12_paths.png", "fig13_15_errors.png", "fig16_wheel_speeds.png", "safety.png"):
        assert (report / fig).stat().st_size > 10_000, fig


def test_report_remakes_a_task_lists_metrics_with_its_tasks_and_last_goals(python_exe, ros_env, ros_domain_id,
                                                                           tmp_path):
    # the bag keeps what no message carries: the goals the launcher measured against (each robot's last task
    # goal, not the scenario's, which a task list moves to the starts) and the tasks' outcomes
    out = tmp_path / "tasks"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(ros_domain_id),
                           "--no-plots", "--quiet", "--tasks", str(REPO / "config/tasks_paper_three_robots.yaml")],
                          env=ros_env, cwd=REPO, capture_output=True, text=True, timeout=HANG_GUARD)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = tmp_path / "report"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(out), "--out", str(report), "--no-plots"],
                          capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    launcher = json.loads((out / "metrics.json").read_text())
    remade = json.loads((report / "metrics.json").read_text())
    assert len(launcher["tasks"]) == 6 and launcher["makespan_s"] is not None
    assert remade == launcher
    for r in ROBOTS:
        assert (report / f"{r}.csv").read_text() == (out / f"{r}.csv").read_text(), r


def test_a_report_replaces_an_earlier_report_and_nothing_else_in_its_folder(bag_run, tmp_path, capsys):
    # report --out DIR deleted every *.csv and *.png of DIR (a copy of docs/ lost its figures), even when it failed
    from mrnav_sim.record.report import default_out, main as report_main

    out, _ = bag_run
    report = tmp_path / "mine"
    report.mkdir()
    for name in ("notes.csv", "photo.png", "scenario.yaml"):
        (report / name).write_text("mine")
    (report / "metrics.json").write_text(json.dumps({"robots": [{"name": "robot7"}]}))  # an earlier report
    (report / "robot7.csv").write_text("old")
    (report / "safety.png").write_text("old")
    broken = tmp_path / "broken" / "bag"  # a bag that cannot be read: nothing is touched
    broken.mkdir(parents=True)
    (broken / "metadata.yaml").write_text((out / "bag" / "metadata.yaml").read_text())
    (broken / "bag.mcap").write_bytes((out / "bag" / "bag.mcap").read_bytes()[:5000])
    assert report_main([str(broken.parent), "--out", str(report), "--no-plots"]) == 2
    assert "cannot read the bag" in capsys.readouterr().err
    assert sorted(p.name for p in report.iterdir()) == ["metrics.json", "notes.csv", "photo.png", "robot7.csv",
                                                       "safety.png", "scenario.yaml"]
    assert report_main([str(out), "--out", str(report), "--no-plots"]) == 0
    assert sorted(p.name for p in report.iterdir()) == ["metrics.json", "notes.csv", "photo.png", *(
        f"{r}.csv" for r in ROBOTS), "scenario.yaml"]  # the earlier report's CSV and figure went, the rest stayed
    assert all((report / n).read_text() == "mine" for n in ("notes.csv", "photo.png", "scenario.yaml"))
    assert default_out(out / "bag") == out / "report"
    assert default_out(tmp_path / "mybag") == tmp_path / "mybag-report"  # beside a bag given alone, not in it


def test_report_refuses_a_folder_without_a_bag(python_exe, tmp_path):
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(tmp_path)], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert proc.returncode == 2
    assert "no rosbag2 here" in proc.stderr and "Traceback" not in proc.stderr


def test_the_bag_is_found_from_a_run_folder_its_folder_or_a_file_in_it_and_a_missing_path_says_so(tmp_path):
    from mrnav_sim.record.bag_run import BagRunError, find_bag

    bag = tmp_path / "run" / "bag"
    bag.mkdir(parents=True)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (bag / "bag.mcap").write_bytes(b"")
    for given in (tmp_path / "run", bag, bag / "bag.mcap", bag / "metadata.yaml"):
        assert find_bag(given) == bag, given
    with pytest.raises(BagRunError, match="no such file or folder"):
        find_bag(tmp_path / "nonexistent")
    (tmp_path / "loose.mcap").write_bytes(b"")
    with pytest.raises(BagRunError, match="loose.mcap: not a file of a rosbag2 .no metadata.yaml beside it."):
        find_bag(tmp_path / "loose.mcap")
    with pytest.raises(BagRunError, match="no rosbag2 here"):
        find_bag(tmp_path / "run" / "..")
    killed = tmp_path / "killed" / "bag"  # a launcher killed by SIGKILL leaves bag.mcap without metadata.yaml
    killed.mkdir(parents=True)
    (killed / "bag.mcap").write_bytes(b"\x89MCAP0\r\n")
    for given in (killed.parent, killed, killed / "bag.mcap"):
        with pytest.raises(BagRunError, match="a bag that was never closed"):
            find_bag(given)


def test_report_never_clears_a_folder_holding_its_bag_or_another_run(tmp_path, capsys):
    # report RUN --out RUN deleted the run, bag included, before reading it; --out OTHER_RUN deleted that run's bag
    from mrnav_sim.record.report import main as report_main

    def fake_run(folder):
        (folder / "bag").mkdir(parents=True)
        (folder / "bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
        (folder / "bag" / "bag.mcap").write_bytes(b"x")
        (folder / "logs").mkdir()
        (folder / "plan.json").write_text("{}")
        (folder / "metrics.json").write_text("{}")
        return sorted(p.relative_to(folder) for p in folder.rglob("*"))

    run, other = tmp_path / "run", tmp_path / "other"
    before, before_other = fake_run(run), fake_run(other)
    for source, out, message in ((run, run, "holds the bag it reads"),
                                 (run / "bag", run / "bag", "holds the bag it reads"),
                                 (run, other, "holds a run of bringup (bag, logs, plan.json)")):
        assert report_main([str(source), "--out", str(out), "--no-plots"]) == 2
        err = capsys.readouterr().err
        assert message in err, err
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before
    assert sorted(p.relative_to(other) for p in other.rglob("*")) == before_other
