"""The launcher's end-of-mission summary (:mod:`mrnav_sim.launch.mission_summary`), from a metrics dictionary."""
from __future__ import annotations

from pathlib import Path

from mrnav_sim.launch.mission_summary import summary_lines, table_lines


def _robot(name, reached=True, yaw=0.0012, plan_s=0.04):
    return {"name": name, "reached_goal": reached, "final_position_error_m": 0.0004 if reached else None,
            "max_abs_error_x_m": 0.0002, "max_abs_error_y_m": 0.0003, "max_abs_error_yaw_rad": yaw,
            "path_length_m": 9.87, "planning_time_s": plan_s, "max_abs_wheel_speed_mps": 0.2512,
            "missed_deadlines": 0}


def _metrics(**extra):
    m = {"robots": [_robot("robot1"), _robot("r2", reached=False, yaw=None, plan_s=None)],
         "min_robot_separation_m": 0.3712, "min_obstacle_clearance_m": None, "real_time_factor": 45.25,
         "sim_time_s": 45.5, "wall_time_s": 1.0055, "collisions": [], "makespan_s": 45.5, "sum_of_costs_s": 94.4}
    m.update(extra)
    return m


def test_table_lines_pad_every_column_to_its_widest_cell():
    lines = table_lines([("a", "bb"), ("ccc", "d")])
    assert lines == ["", "a    bb", "---  --", "ccc  d "]


def test_the_summary_gives_each_robot_a_row_the_run_figures_and_the_verdict():
    lines = summary_lines(_metrics(), {"robot1": 0.0}, ["a note"], {}, Path("runs/x"))
    header, rule, row1, row2 = lines[1:5]
    assert header.split() == ["robot", "reached", "final", "err", "max|ex|", "max|ey|", "max|eyaw|", "length",
                              "plan", "time", "delay", "max", "wheel", "missed"]
    assert set(rule) == {"-", " "} and len(rule) == len(header) == len(row1) == len(row2)
    assert row1.split()[:3] == ["robot1", "yes", "0.04"] and "0.0012 rad" in row1 and "40 ms" in row1
    assert "0.0 s" in row1 and "0.251 m/s" in row1
    # a robot without a yaw error, planning time or delay shows "-" there; the columns stay aligned
    assert row2.split()[:3] == ["r2", "NO", "-"] and row2.index("NO") == row1.index("yes")
    text = "\n".join(lines)
    assert "simulated 45.5 s in 1.0 s wall (x45.2 real time); min robot separation 0.371 m, " \
           "min obstacle clearance -, collisions 0" in text
    assert "makespan 45.5 s (last arrival), sum of costs 94.4 s (sum of arrival times)" in text
    assert "planned in" not in text  # r2's planning time is not known: no plan time of the fleet either
    known = _metrics()
    for r, s in zip(known["robots"], (0.04, 0.06)):
        r["planning_time_s"] = s
    assert "(sum of arrival times); planned in 0.10 s" in "\n".join(summary_lines(known, {}, [], {}, Path("runs/x")))
    assert "note: a note" in lines
    assert lines[-2] == "MISSION COMPLETE: every robot reached its goal with no collision"
    assert lines[-1] == "results in runs/x/ (metrics.json, <robot>.csv, figures, bag/, logs/)"


def test_a_failed_mission_names_who_failed_and_its_tasks_get_a_table():
    tasks = [{"index": 0, "robot": "r2", "goal": [1.0, 2.5], "result": "ABORTED", "started_s": 3.0,
              "arrival_s": None, "final_position_error_m": None}]
    lines = summary_lines(_metrics(makespan_s=None, sum_of_costs_s=None, tasks=tasks), {}, [],
                          {"r2": "did not reach its goal (1.20 m away)"}, Path("o"), plots=False, bag=False)
    task_header = next(i for i, line in enumerate(lines) if line.startswith("task"))
    assert lines[task_header + 2].split() == ["0", "r2", "(1.00,", "2.50)", "ABORTED", "3.0", "s", "-", "-"]
    assert "makespan -, sum of costs -: not every robot arrived" in lines
    assert lines[-3:] == ["MISSION FAILED:", "  r2: did not reach its goal (1.20 m away)",
                          "results in o/ (metrics.json, <robot>.csv, logs/)"]
    # robots that failed for the very same reason share a line; other reasons keep theirs, in the order given
    same = "did not reach its goal (never moved: no simulation step ran; controller: WAITING_FOR_PLAN)"
    lines = summary_lines(_metrics(makespan_s=None, sum_of_costs_s=None), {}, [],
                          {"r1": same, "r2": "did not reach its goal (1.20 m away)", "r3": same}, Path("o"),
                          plots=False, bag=False)
    assert lines[-4:-1] == ["MISSION FAILED:", f"  r1, r3 (each): {same}", "  r2: did not reach its goal (1.20 m away)"]


def test_many_failures_for_one_reason_are_named_in_ranges_on_a_short_line():
    """A task list of 10 000 tasks that timed out printed "task 383, task 384, ... task 9999 (each): robot1: not
    started" on one line of 105 kB: runs of consecutive numbers are ranges now, and at most SHOWN_NAMES items are
    listed before how many more there are."""
    from mrnav_sim.launch.mission_summary import SHOWN_NAMES, names_text

    why = "robot1: not started"
    failures = {f"task {i}": why for i in range(383, 10000)} | {"task 12": "robot2: aborted"}
    lines = summary_lines(_metrics(makespan_s=None, sum_of_costs_s=None), {}, [], failures, Path("o"),
                          plots=False, bag=False)
    assert f"  task 383 to task 9999 (each): {why}" in lines and "  task 12: robot2: aborted" in lines
    assert max(len(line) for line in lines) < 200
    assert names_text(["r1", "r2", "r4", "r5", "r6", "w"]) == "r1, r2, r4 to r6, w"
    scattered = [f"task {i}" for i in range(0, 200, 2)]
    text = names_text(scattered)
    assert text.startswith("task 0, task 2, ") and text.endswith(f" ... and {100 - SHOWN_NAMES} more"), text


def test_a_mission_that_never_started_gets_no_table_of_dashes():
    never = _metrics(robots=[_robot("r1", reached=False), _robot("r2", reached=False)], sim_time_s=0.0,
                     makespan_s=None, sum_of_costs_s=None)
    lines = summary_lines(never, {}, [], {"planner": "node planner exited with code 3: no path for robot r1"},
                          Path("o"))
    assert lines[0] == "\nno simulation step ran: none of the 2 robot(s) moved (why: MISSION FAILED below)"
    assert not any(line.startswith("robot ") for line in lines) and "MISSION FAILED:" in lines
    # ... but a mission that ran, or one without failures, keeps its table
    assert any(line.startswith("robot ") for line in summary_lines(never, {}, [], {}, Path("o")))
    ran = _metrics(robots=[_robot("r1", reached=False)], makespan_s=None, sum_of_costs_s=None)
    assert any(line.startswith("robot ") for line in summary_lines(ran, {}, [], {"r1": "far"}, Path("o")))


def test_goals_with_a_yaw_add_the_final_heading_error_column_and_task_yaws():
    robots = [dict(_robot("robot1"), final_yaw_error_rad=0.0123), dict(_robot("r2"), final_yaw_error_rad=None),
              dict(_robot("r3"), final_yaw_error_rad=-0.00001)]
    tasks = [{"index": 0, "robot": "robot1", "goal": [6.2, 6.2], "yaw": 1.5708, "result": "reached",
              "started_s": 0.0, "arrival_s": 30.0, "final_position_error_m": 0.0001}]
    lines = summary_lines(_metrics(robots=robots, tasks=tasks), {}, [], {}, Path("o"))
    header, rule, row1, row2 = lines[1:5]
    assert header.split()[-3:] == ["final", "yaw", "err"] and len(rule) == len(header) == len(row1)
    assert row1.rstrip().endswith("0.0123 rad") and row2.split()[-1] == "-"
    assert lines[5].rstrip().endswith(" 0.0000 rad"), lines[5]  # not -0.0000
    task_row = lines[next(i for i, line in enumerate(lines) if line.startswith("task")) + 2]
    assert "(6.20, 6.20, 1.57 rad)" in task_row
    # no goal yaw anywhere: the table as before, without the column
    plain = summary_lines(_metrics(), {}, [], {}, Path("o"))
    assert "yaw err" not in plain[1]


def test_a_robot_whose_last_goal_served_was_canceled_says_so():
    robots = [dict(_robot("robot1"), served_goal_result="canceled"), dict(_robot("r2"), served_goal_result=None)]
    lines = summary_lines(_metrics(robots=robots), {}, [], {}, Path("o"))
    assert lines[3].split()[:2] == ["robot1", "canceled"] and lines[4].split()[:2] == ["r2", "yes"]
    # and the verdict does not say that every robot reached its goal (it ended "every robot reached its goal")
    assert lines[-2] == ("MISSION COMPLETE: every robot reached the end of its last plan with no collision (the last "
                         "goal served to robot1 was not reached: canceled)")
    # a refused last goal (the robot stands at the end of its plan before it) and one given up: named, each way once
    robots = [dict(_robot(n), served_goal_result=how) for n, how in
              (("a", "rejected"), ("b", "succeeded"), ("c", "aborted"), ("d", "rejected"))]
    lines = summary_lines(_metrics(robots=robots), {}, [], {}, Path("o"))
    assert lines[-2].endswith("(the last goal served to a, c, d was not reached: rejected or aborted)"), lines[-2]


def test_failures_by_reason_name_the_robots_that_share_one():
    """The progress line of a fleet whose controllers refused the model said one long message twice, unnamed."""
    from mrnav_sim.launch.mission_summary import by_reason

    same = "controller FAULT before the start: cannot use MERNN model m.json: trained for sample_time = 0.1"
    assert by_reason({"dock1": same, "dock2": same}) == [f"dock1, dock2 (each): {same}"]
    assert by_reason({"r1": same, "planner": "exited with code 3", "r2": same}) == [
        f"r1, r2 (each): {same}", "planner: exited with code 3"]
    assert by_reason({}) == []


def test_robots_that_reached_their_goals_on_a_drifting_odometry_only_are_named():
    """Under heavy odometry drift a run said "makespan -, sum of costs -: not every robot arrived", then "MISSION
    COMPLETE: every robot reached its goal": the controllers judge their goals on the odometry, the arrival times
    are measured on the true pose. The summary now names the robots and says why."""
    m = _metrics(makespan_s=None, sum_of_costs_s=None)
    m["robots"] = [_robot("r1"), _robot("r3"), _robot("r4")]
    m["robots"][0]["arrival_time_s"] = 40.0
    for r, err in zip(m["robots"][1:], (0.0261, 0.0364)):
        r.update(arrival_time_s=None, final_position_error_m=err, max_odom_drift_m=0.045)
    lines = summary_lines(m, {}, [], {}, Path("o"))
    assert [x.split()[:3] for x in lines[3:6]] == [["r1", "yes", "0.04"], ["r3", "yes", "(odom)"],
                                                    ["r4", "yes", "(odom)"]]
    assert "makespan -, sum of costs -: not every robot arrived (within 2 cm of its goal, true pose)" in lines
    assert ("note: r3, r4 reported their goals reached on the odometry, but end 2.61 cm, 3.64 cm from them in the "
            "true pose, beyond the 2 cm the arrival times are measured at (odometry drift, up to 4.50 cm)") in lines
    assert lines[-2] == ("MISSION COMPLETE: every robot reached its goal with no collision, as its odometry saw it "
                         "(r3, r4: beyond 2 cm in the true pose, see the note above)")
    # every robot arrived: the plain verdict
    for r in m["robots"]:
        r["arrival_time_s"] = 40.0
    lines = summary_lines(m, {}, [], {}, Path("o"))
    assert lines[-2] == "MISSION COMPLETE: every robot reached its goal with no collision"
    assert not any("on the odometry" in x for x in lines)
