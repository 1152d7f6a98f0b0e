"""Bad output paths, reused run folders, held ROS domains and unreachable references: exit 2 with a message.

Every case here is refused before any node starts or any work is done, so these tests are quick;
the one that needs a graph (another graph already publishing on the domain) starts only the
launcher.
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from mrnav_controller.evaluation.reference_csv import write_reference
from mrnav_controller.evaluation.track import main as track_main
from mrnav_planner.plan import main as plan_main
from mrnav_sim.launch.output_dir import OutputError, prepare_output_dir

from conftest import CONFIG, REPO

PAPER = CONFIG / "paper_three_robots.yaml"
UNWRITABLE = "/proc/mrnav-no-such-dir/x"  # procfs: nothing can be created there, not even by root
HANG_GUARD = 240.0  # [s] only bounds a hang


def bringup(python_exe, env, *args, timeout=HANG_GUARD) -> subprocess.CompletedProcess:
    return subprocess.run([python_exe, "-m", "mrnav_sim.bringup", *args], env=env, cwd=REPO, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture
def ref_csv(tmp_path):
    k = np.arange(101)
    path = tmp_path / "ref.csv"
    write_reference(path, np.column_stack([0.02 * k, 0.3 * np.sin(0.02 * k)]), 0.1)
    return path


def test_bringup_unwritable_out_exits_2_without_traceback(python_exe, ros_env):
    proc = bringup(python_exe, ros_env, "--out", UNWRITABLE, timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "cannot create the folder" in proc.stderr and "Traceback" not in proc.stderr
    assert "mrnav: scenario" not in proc.stdout  # nothing was started


@pytest.mark.parametrize("flag", ["--out", "--plot"])
def test_plan_unwritable_output_exits_2(tmp_path, capsys, flag):
    paths = {"--out": str(tmp_path / "o.json"), "--plot": None, flag: UNWRITABLE + (".json" if flag == "--out"
                                                                                     else ".png")}
    argv = ["--scenario", str(PAPER)] + [a for k, v in paths.items() if v for a in (k, v)]
    with pytest.raises(SystemExit) as exc:
        plan_main(argv)
    assert exc.value.code == 2
    assert f"{flag} {UNWRITABLE}" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()


def test_plan_creates_the_output_folders(tmp_path):
    """``plan`` writes into folders that do not exist yet, as ``track``, ``train`` and ``bringup`` do."""
    out, fig = tmp_path / "new" / "deeper" / "plan.json", tmp_path / "figs" / "paths.png"
    assert plan_main(["--scenario", str(PAPER), "--out", str(out), "--plot", str(fig)]) == 0
    assert json.loads(out.read_text())["robots"] and fig.stat().st_size > 0


def test_refused_commands_create_no_output_folder(tmp_path, ref_csv, capsys):
    """A bad scenario or reference, a bad seed, a bad figure suffix beside a good --out: exit 2, no folder made."""
    new = tmp_path / "new"
    runs = [(plan_main, ["--scenario", str(tmp_path / "missing.yaml"), "--out", str(new / "a" / "p.json")]),
            (plan_main, ["--scenario", str(PAPER), "--out", str(new / "b" / "p.json"), "--plot", str(new / "c.xyz")]),
            (track_main, ["--reference", str(tmp_path / "missing.csv"), "--out", str(new / "d" / "r.json")]),
            (track_main, ["--reference", str(ref_csv), "--out", str(new / "e" / "r.json"), "--seed", "-1"]),
            (track_main, ["--reference", str(ref_csv), "--out", str(new / "f" / "r.json"),
                          "--plot", str(new / "g" / "t.xyz")])]
    for command, argv in runs:
        try:
            code = command(argv)
        except SystemExit as exc:  # (plan's argument errors exit through argparse)
            code = exc.code
        assert code == 2, argv
        assert not new.exists(), f"{argv} left {sorted(str(p) for p in new.rglob('*'))}"
    assert "--seed must be >= 0, got -1" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--out", "--plot"])
def test_track_unwritable_output_exits_2(tmp_path, ref_csv, capsys, flag):
    args = {"--out": str(tmp_path / "r.json"), flag: UNWRITABLE + (".json" if flag == "--out" else ".png")}
    assert track_main(["--reference", str(ref_csv), *[a for kv in args.items() for a in kv]]) == 2
    assert "cannot write the file" in capsys.readouterr().err


def test_track_output_under_a_file_says_so(tmp_path, ref_csv, capsys):
    """``--out REF.csv/r.json`` (a path under a file): refused naming the file in the way, not "File exists"."""
    out = ref_csv / "r.json"
    assert track_main(["--reference", str(ref_csv), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{ref_csv} is a file, not a folder" in err and "File exists" not in err


def test_track_refuses_a_reference_that_jumps(tmp_path, capsys):
    xy = np.column_stack([np.linspace(0.0, 1.0, 50), np.zeros(50)])
    xy[25:, 0] += 4.6  # a 4.6 m jump in one 0.1 s step
    path = tmp_path / "jump.csv"
    write_reference(path, xy, 0.1)
    assert track_main(["--reference", str(path), "--out", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "t = 2.40 s" in err and "no robot can follow it" in err
    assert not (tmp_path / "r.json").exists()


def test_track_warns_about_a_turn_too_tight_for_its_speed(tmp_path, capsys):
    # 0.9 m/s (below the 1 m/s limit) around a 0.1 m circle: the outer wheel would need 0.9 * 2 = 1.8 m/s.
    t = np.arange(60) * 0.1
    xy = 0.1 * np.column_stack([np.cos(9.0 * t), np.sin(9.0 * t)])
    path = tmp_path / "tight.csv"
    write_reference(path, xy, 0.1)
    assert track_main(["--reference", str(path), "--out", str(tmp_path / "r.json")]) == 0
    err = capsys.readouterr().err
    assert "warning:" in err and "saturated" in err


def test_reused_out_folder_is_refused_without_overwrite(python_exe, ros_env, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "metrics.json").write_text('{"old": true}\n')
    (out / "robot1.csv").write_text("t\n")
    proc = bringup(python_exe, ros_env, "--out", str(out), timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "already holds a run" in proc.stderr and "--overwrite" in proc.stderr
    assert (out / "metrics.json").read_text() == '{"old": true}\n'  # untouched


def test_overwrite_clears_only_the_run_files(tmp_path):
    out = tmp_path / "run"
    (out / "logs").mkdir(parents=True)
    (out / "bag").mkdir()
    (out / "report").mkdir()  # re-made from the old run's bag: it would describe a run no longer there
    for name in ("plan.json", "nodes.json", "robot9.csv", "fig12_paths.png", "notes.txt", "results.csv", "photo.png"):
        (out / name).write_text("old")
    (out / "metrics.json").write_text(json.dumps({"robots": [{"name": "robot9"}]}))
    with pytest.raises(OutputError, match="already holds a run"):
        prepare_output_dir(out, overwrite=False)
    prepare_output_dir(out, overwrite=True)
    # the user's own files stay, CSVs and pictures too: only the old run's robots' CSVs and its figures go
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "photo.png", "results.csv"]
    prepare_output_dir(out, overwrite=False)  # and they are no run


def test_overwrite_keeps_the_inputs_in_the_folder_and_clears_the_map_copy(tmp_path):
    import shutil

    from mrnav_sim.launch.bringup import _inputs, parse_args
    from mrnav_sim.model.scenario import load_scenario, with_map_in

    run = tmp_path / "run"  # a run of the lab map, whose scenario.yaml and map copy are run again into it
    run.mkdir()
    (run / "scenario.yaml").write_text(yaml.safe_dump(with_map_in(load_scenario(CONFIG / "lab_map.yaml"), run)))
    for name in ("metrics.json", "robot1.csv"):
        (run / name).write_text("old")
    again = load_scenario(run / "scenario.yaml")
    args = parse_args(["--scenario", str(run / "scenario.yaml"), "--out", str(run), "--overwrite"])
    keep = _inputs(again, (run / "scenario.yaml").resolve(), args)
    assert {p.resolve() for p in keep if p} >= {(run / n).resolve() for n in ("scenario.yaml", "map.yaml", "map.pgm")}
    prepare_output_dir(run, overwrite=True, keep=keep)
    assert sorted(p.name for p in run.iterdir()) == ["map.pgm", "map.yaml", "scenario.yaml"]
    prepare_output_dir(run, overwrite=False, keep=keep)  # the inputs alone are no earlier run
    other = tmp_path / "other"  # another scenario's run into the folder: the old map copy goes
    shutil.copytree(run, other)
    (other / "scenario.yaml").unlink()
    prepare_output_dir(other, overwrite=True, keep=[PAPER])
    assert list(other.iterdir()) == []


def test_run_writing_its_scenario_over_its_input_is_refused(python_exe, ros_env, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "scenario.yaml").write_text(PAPER.read_text())
    proc = bringup(python_exe, ros_env, "--scenario", str(out / "scenario.yaml"), "--out", str(out), "--overwrite",
                   "--disturbances", str(CONFIG / "disturbances" / "realistic.yaml"), timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "holds the scenario this run reads" in proc.stderr and "--disturbances" in proc.stderr
    assert (out / "scenario.yaml").read_text() == PAPER.read_text()


def test_domain_held_by_another_run_is_refused_naming_it(python_exe, ros_env, tmp_path):
    from mrnav_sim.ros.domain import pick_domain_id, release_domain_id

    domain = pick_domain_id()  # a free domain, handed to a separate holder process below
    release_domain_id(domain)
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys; from mrnav_sim.ros.domain import claim_domain_id, record_holder\n"
        f"assert claim_domain_id({domain}); record_holder({domain}, out='/somewhere/else')\n"
        "print('held', flush=True); sys.stdin.read()")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        proc = bringup(python_exe, ros_env, "--out", str(tmp_path / "run"), "--domain-id", str(domain), timeout=60)
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert f"ROS_DOMAIN_ID={domain} is held by another mrnav run" in proc.stderr
    assert f"pid {holder.pid}" in proc.stderr and "/somewhere/else" in proc.stderr
    assert "mrnav: scenario" not in proc.stdout
    assert not (tmp_path / "run").exists(), "a refused run leaves no run folder"


def test_bringup_checks_its_task_list_and_disturbances_before_it_makes_the_run_folder(tmp_path, capsys):
    from mrnav_sim.launch.bringup import main as bringup_main

    out = tmp_path / "run"
    for flag in ("--tasks", "--disturbances"):
        assert bringup_main(["--scenario", str(PAPER), "--out", str(out), flag, str(tmp_path / "none.yaml")]) == 2
        assert "none.yaml" in capsys.readouterr().err
        assert not out.exists(), flag


def test_bringup_without_its_config_folder_says_to_set_mrnav_config(tmp_path, capsys, monkeypatch):
    """Installed by colcon away from the repository, bringup looked for config/ under install/ and said only
    "invalid scenario .../install/mrnav_sim/lib/config/paper_three_robots.yaml: file not found"."""
    from mrnav_sim.launch.bringup import main as bringup_main

    monkeypatch.setenv("MRNAV_CONFIG", str(tmp_path / "nowhere"))
    assert bringup_main(["--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert f"no mrnav config folder at {tmp_path / 'nowhere'} ($MRNAV_CONFIG)" in err and "set MRNAV_CONFIG" in err
    assert not (tmp_path / "run").exists()


def test_bringup_warns_that_a_model_is_not_used_by_another_controller(tmp_path, capsys):
    from mrnav_sim.launch.bringup import main as bringup_main

    model = tmp_path / "m.json"
    model.write_text("{}")
    # (refused afterwards for its missing task list: nothing runs)
    assert bringup_main(["--scenario", str(PAPER), "--out", str(tmp_path / "run"), "--controller", "kanayama",
                         "--model", str(model), "--tasks", str(tmp_path / "none.yaml")]) == 2
    assert "warning: --model is the MERNN's: not used with --controller kanayama" in capsys.readouterr().err


def test_a_foreign_graph_on_the_domain_is_refused(python_exe, ros_env, ros_domain_id, rclpy_context, tmp_path):
    """Another graph's planner already publishes a latched plan on the domain: the run must not take it for its own."""
    import rclpy
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor

    from mrnav_sim.ros import topics

    node = rclpy.create_node("planner_node", context=rclpy_context)  # the other graph's planner
    pub = node.create_publisher(PathMsg, "/robot1/plan", topics.LATCHED)
    msg = PathMsg()
    msg.header.frame_id = "map"
    pub.publish(msg)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    out = tmp_path / "run"
    with open(tmp_path / "launcher.log", "w") as log:
        proc = subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id",
                                 str(ros_domain_id), "--no-plots"], env=ros_env, cwd=REPO, stdout=log,
                                stderr=subprocess.STDOUT)
    try:
        from rosutil import spin_until

        spin_until(ex, lambda: proc.poll() is not None, HANG_GUARD, "the launcher to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        node.destroy_node()
    text = (tmp_path / "launcher.log").read_text()
    assert proc.returncode == 2, text
    assert "another ROS graph runs on" in text and "/robot1/plan is published by" in text
    assert "not started by this run" in text
    assert json.loads((out / "metrics.json").read_text())["failures"]["mission"].startswith("another ROS graph")
    assert "simulated time started" not in text


def test_fastdds_gid_names_the_owning_process():
    from mrnav_sim.ros.graph_identity import endpoint_pid16, is_foreign

    gid = bytes.fromhex("010f78fdda1d34d80000000000001303")  # a publisher of pid 7642 = 0x1dda
    assert endpoint_pid16(gid) == 0x1DDA
    assert not is_foreign(gid, [7642]) and is_foreign(gid, [7658])
    assert is_foreign(gid, [0x1DDA + 0x10000]) is False  # only the low 16 bits are known
    assert endpoint_pid16(bytes.fromhex("01030000da1d")) is None and not is_foreign(bytes(16), [1])  # not Fast DDS


@pytest.mark.parametrize("name, expected", [
    ("paper-three-robots", "paper-three-robots"), ("my room/2", "my_room_2"), ("../up", "_up"), ("..", "scenario"),
])
def test_the_default_run_folder_is_one_plain_folder_under_runs(name, expected, tmp_path, monkeypatch):
    from mrnav_sim.launch.bringup import _default_out

    monkeypatch.chdir(tmp_path)
    out = _default_out(name)
    assert out.parent.as_posix() == "runs" and out.name.endswith("-" + expected), out


def test_bringup_refuses_hold_and_serve_together(tmp_path, capsys):
    """--hold (robots parked, no goals) and --serve (goals served) both keep the graph after the mission: the
    planner served goals while the launcher said the robots were held. One of them must be given."""
    from mrnav_sim.launch.bringup import main as bringup_main

    with pytest.raises(SystemExit) as exc:
        bringup_main(["--scenario", str(PAPER), "--out", str(tmp_path / "run"), "--hold", "--serve"])
    assert exc.value.code == 2
    assert "--hold and --serve both keep the graph after the mission: give one" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
