"""Whole graph on fleets: a two-robot swap, a corridor with a bay planned in two phases, a T-junction planned one
robot at a time; coordinated references driven by the real nodes with zero contacts."""
from __future__ import annotations

import json

from mrnav_sim.model.scenario import load_scenario

from conftest import CONFIG
from test_graph import launch

SWAP = CONFIG / "swap_two_robots.yaml"
HANG_GUARD = 240.0  # [s] only bounds a hang; never a performance assertion


def _drive(tmp_path, python_exe, ros_env, ros_domain_id, scenario):
    """The whole graph on ``scenario`` (lockstep, no figures), ended with exit 0: (run, stdout, metrics, plan)."""
    run = launch(python_exe, ros_env, ros_domain_id, tmp_path / "out", "--no-plots", "--scenario", str(scenario))
    try:
        code = run.proc.wait(timeout=HANG_GUARD)
    finally:
        if run.proc.poll() is None:
            run.proc.kill()
    stdout = run.log.read_text()
    assert code == 0, stdout
    return (run, stdout, json.loads((run.out / "metrics.json").read_text()),
            json.loads((run.out / "plan.json").read_text()))


def test_swap_runs_with_zero_contacts_and_reports_makespan(tmp_path, python_exe, ros_env, ros_domain_id):
    scn = load_scenario(SWAP)
    run, stdout, metrics, plan = _drive(tmp_path, python_exe, ros_env, ros_domain_id, SWAP)
    assert metrics["collisions"] == []
    assert metrics["min_robot_separation_m"] >= 2 * scn.robot.radius + scn.clearance - 0.005
    assert all(r["reached_goal"] for r in metrics["robots"])
    arrivals = [r["arrival_time_s"] for r in metrics["robots"]]
    assert metrics["makespan_s"] == max(arrivals)
    assert abs(metrics["sum_of_costs_s"] - sum(arrivals)) < 1e-9
    # each robot arrives about when its reference ends (tracking within centimetres, arrival within 2 cm)
    for r, p in zip(metrics["robots"], plan["robots"]):
        assert abs(r["arrival_time_s"] - p["reference"]["t"][-1]) < 3.0, (r, p["reference"]["t"][-1])
    assert f"makespan {metrics['makespan_s']:.1f} s" in stdout
    # the two robots really swapped: one of them left the straight line to let the other pass
    assert any("detour" in n or "waits" in n for p in plan["robots"] for n in p["notes"])
    # the bag lists every robot's action topics, though the planner offers them only after its first plans and
    # this mission is over within a fraction of a second of wall time (shorter than the recorder's look-up period)
    from rosbags.highlevel import AnyReader

    with AnyReader([run.out / "bag"]) as reader:
        topics = {c.topic for c in reader.connections}
    for name in scn.robot_names:
        assert {f"/{name}/navigate_to_pose/_action/feedback", f"/{name}/navigate_to_pose/_action/status"} <= topics


def test_a_fleet_planned_in_two_phases_runs_with_zero_contacts(tmp_path, python_exe, ros_env, ros_domain_id):
    """``config/corridor_three_one_bay.yaml`` (tests/test_bays.py): no attempt places it in one go, so c first drives
    into the bay and turns in place there where its next path starts (mid-reference: the controllers' rotation law
    takes over there), then every robot drives to its goal; the real graph drives it with zero contacts. (The 2 x 2
    grid mirrored in place that this test drove before is now planned one robot at a time, which beats its two
    phases: tests/test_step_aside.py.)"""
    bay = CONFIG / "corridor_three_one_bay.yaml"
    scn = load_scenario(bay)
    _run, _stdout, metrics, plan = _drive(tmp_path, python_exe, ros_env, ros_domain_id, bay)
    assert any("placed in two phases" in n for n in plan["notes"]), plan["notes"]
    waiter = [p for p in plan["robots"] if any(n.startswith("waits aside in a bay at (") for n in p["notes"])]
    assert len(waiter) == 1 and any("turns in place there" in n for n in waiter[0]["notes"]), plan["robots"]
    assert metrics["collisions"] == []
    assert metrics["min_robot_separation_m"] >= 2 * scn.robot.radius + scn.clearance - 0.005
    for r in metrics["robots"]:
        assert r["reached_goal"] and r["final_position_error_m"] < 0.02, r
        assert max(r["max_abs_error_x_m"], r["max_abs_error_y_m"]) < 0.02, r  # the turns tracked on the spot


def test_a_fleet_planned_one_robot_at_a_time_runs_with_zero_contacts(tmp_path, python_exe, ros_env, ros_domain_id):
    """``config/tee_junction.yaml`` (tests/test_pebbles.py): neither one phase nor two place it, so it is planned one
    robot at a time; robots stop mid-way (in the stem, in its mouth), reverse on the spot and go on, and the real
    graph drives it with zero contacts, every robot at its goal and within centimetres of its reference."""
    tee = CONFIG / "tee_junction.yaml"
    scn = load_scenario(tee)
    _run, stdout, metrics, plan = _drive(tmp_path, python_exe, ros_env, ros_domain_id, tee)
    assert any(n.startswith("placed one robot at a time") for n in plan["notes"]), plan["notes"]
    assert any(any("one robot at a time: stops at" in n for n in p["notes"]) for p in plan["robots"])
    assert metrics["collisions"] == []
    assert metrics["min_robot_separation_m"] >= 2 * scn.robot.radius + scn.clearance - 0.005
    for r, p in zip(metrics["robots"], plan["robots"]):
        assert r["reached_goal"] and r["final_position_error_m"] < 0.02, r
        assert max(r["max_abs_error_x_m"], r["max_abs_error_y_m"]) < 0.02, r
        assert abs(r["arrival_time_s"] - p["reference"]["t"][-1]) < 3.0, (r, p["reference"]["t"][-1])
    assert "MISSION COMPLETE" in stdout
