"""Which processes the launcher starts (--compose, --only, --robots) and the container's spec file; no ROS."""
from __future__ import annotations

import json

import pytest

from mrnav_sim.launch.bringup import main, parse_args
from mrnav_sim.ros.container import read_spec
from mrnav_sim.launch.graph_layout import compose, select
from mrnav_sim.launch.processes import NodeSpec

from conftest import CONFIG


def _specs():
    specs = [NodeSpec("planner", "mrnav_planner.planner_node", ["-p", "seed:=0"]),
             NodeSpec("sim", "mrnav_sim.sim.sim_node", ["-p", "mode:=lockstep"])]
    for r in ("r1", "r2", "r3"):
        specs.append(NodeSpec(f"controller_{r}", "mrnav_controller.controller_node", ["-r", f"__ns:=/{r}"],
                              robot=r, critical=False))
    return specs


def test_none_keeps_one_process_per_node(tmp_path):
    assert [s.name for s in compose(_specs(), "none", tmp_path)] == [s.name for s in _specs()]
    assert not list(tmp_path.iterdir())


def test_controllers_share_one_container_with_their_own_arguments(tmp_path):
    procs = compose(_specs(), "controllers", tmp_path)
    assert [p.name for p in procs] == ["planner", "sim", "controllers"]
    box = procs[-1]
    assert box.module == "mrnav_sim.ros.container" and box.robots == ("r1", "r2", "r3") and not box.critical
    assert all(box.serves(r) for r in ("r1", "r2", "r3")) and not box.serves("r4")
    members = read_spec(box.args[box.args.index("--spec") + 1])
    assert [(m.kind, m.robot, list(m.ros_args)) for m in members] == [
        ("controller", r, ["-r", f"__ns:=/{r}"]) for r in ("r1", "r2", "r3")]


def test_all_puts_every_node_in_one_critical_container(tmp_path):
    (box,) = compose(_specs(), "all", tmp_path)
    assert box.critical and box.robots == ("r1", "r2", "r3")
    kinds = [m.kind for m in read_spec(tmp_path / "graph.json")]
    assert kinds == ["planner", "sim", "controller", "controller", "controller"]
    with pytest.raises(ValueError, match="compose mode"):
        compose(_specs(), "some", tmp_path)


def test_only_and_robots_select_parts_of_the_graph():
    assert [s.name for s in select(_specs(), ("planner", "sim"))] == ["planner", "sim"]
    assert [s.name for s in select(_specs(), ("controllers",), ("r2",))] == ["controller_r2"]
    assert [s.name for s in select(_specs(), ("sim", "controllers"), ("r1", "r3"))] == [
        "sim", "controller_r1", "controller_r3"]


def test_spec_file_errors_are_readable(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"nodes": [{"name": "x", "kind": "teleporter"}]}))
    with pytest.raises(ValueError, match="unknown kind 'teleporter'"):
        read_spec(bad)
    with pytest.raises(ValueError, match="spec file"):
        read_spec(tmp_path / "missing.json")


@pytest.mark.parametrize("argv, message", [
    (["--only", "planner,teleporter", "--domain-id", "5"], "--only"),
    (["--only", "controllers"], "--domain-id"),
    (["--robots", "robot1", "--only", "planner,sim", "--domain-id", "5"], "--only must include 'controllers'"),
    (["--robots", "robot1"], "--robots starts some robots' controllers for a graph split over hosts: give --only"),
    (["--robots", "robot1", "--domain-id", "5"], "give --only too"),  # (it used to wait for the others' controllers)
    (["--robots", "robot1,robot1", "--only", "controllers", "--domain-id", "5"], "robot1 named more than once"),
    (["--compose", "some"], "--compose"),
])
def test_bad_distribution_arguments_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_unknown_robot_exits_2_before_starting_anything(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["--scenario", str(CONFIG / "paper_three_robots.yaml"), "--robots", "robot1,robot9",
                 "--only", "controllers", "--domain-id", "5", "--out", str(out)])
    assert code == 2
    assert "robot9 not in scenario" in capsys.readouterr().err
    assert not out.exists()


def test_parts_and_modes_parse():
    args = parse_args(["--only", "sim,planner", "--domain-id", "7", "--discovery", "subnet", "--compose", "all"])
    assert args.only == ("planner", "sim") and args.discovery == "subnet" and args.compose == "all"
    args = parse_args(["--only", "controllers", "--robots", "robot1, robot3", "--domain-id", "7"])
    assert args.robots == ("robot1", "robot3")


def test_the_scenario_may_be_the_first_argument(capsys):
    dense = CONFIG / "dense_room.yaml"
    assert parse_args([str(dense), "--domain-id", "7"]).scenario == dense
    assert parse_args(["--scenario", str(dense)]).scenario == dense
    assert parse_args([]).scenario == CONFIG / "paper_three_robots.yaml"  # the default, with neither
    with pytest.raises(SystemExit) as exc:
        parse_args([str(dense), "--scenario", str(CONFIG / "swap_two_robots.yaml")])
    assert exc.value.code == 2 and "two scenarios given" in capsys.readouterr().err
