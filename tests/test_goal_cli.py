"""The ``mrnav-goal`` result line (pure formatting, no graph) and its output to a pipe that closes."""
from __future__ import annotations

import math

from mrnav_planner.goal import result_line


def test_rejected_goal_shows_the_reason_without_a_final_error():
    line = result_line(1, "goal (30.000, 2.000) is outside the workspace [0.0, 0.0, 7.0, 7.0]", 27.0)
    assert line == "result: rejected: goal (30.000, 2.000) is outside the workspace [0.0, 0.0, 7.0, 7.0]"


def test_driven_goals_show_the_final_error_in_cm():
    assert result_line(0, "", 0.00004) == "result: reached (final position error 0.00 cm)"
    # a goal given up on the way left the robot where it stopped: how far from the goal, not a "final error"
    assert result_line(2, "canceled by the client", 3.0664) == \
        "result: canceled: canceled by the client (stopped 3.07 m from the goal)"
    assert result_line(3, "robot stopped: watchdog", 0.5) == "result: aborted: robot stopped: watchdog (stopped 0.50 m " \
        "from the goal)"
    assert result_line(3, "preempted by a newer goal", math.nan) == "result: aborted: preempted by a newer goal"
    # the robot drove on to the newer goal: it did not stop there
    assert result_line(3, "preempted by a newer goal", 1.234) == \
        "result: aborted: preempted by a newer goal (1.23 m from the goal when the newer one came)"
    assert result_line(2, "canceled by the client; a newer goal came before its stop began", 0.5).endswith(
        "(0.50 m from the goal when the newer one came)")
    assert result_line(7, "", 0.01) == "result: code 7 (final position error 1.00 cm)"
    # a goal with a yaw, reached: its heading error too
    assert result_line(0, "", 0.0002, -0.01234) == \
        "result: reached (final position error 0.02 cm, heading error -0.0123 rad)"


def test_a_goal_without_a_yaw_has_an_all_zero_orientation_and_one_with_a_yaw_its_heading():
    """Without ``--yaw`` the goal says "no goal heading" (all zero); a message's default quaternion (w = 1) would
    make the robot turn to a heading of 0 at the goal."""
    from mrnav_planner.goal import make_goal

    q = make_goal(3.0, 2.0).pose.pose.orientation
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 0.0)
    g = make_goal(3.0, 2.0, 1.2)
    q = g.pose.pose.orientation
    assert math.isclose(2.0 * math.atan2(q.z, q.w), 1.2) and g.pose.header.frame_id == "map"
    assert (g.pose.pose.position.x, g.pose.pose.position.y) == (3.0, 2.0)


def test_a_reader_that_goes_away_ends_the_output_not_the_command(python_exe):
    # mrnav-goal ... | head -3 ended in a BrokenPipeError traceback, the goal left running and not waited for
    import subprocess

    code = ("import sys; from mrnav_planner.goal import _out\n"
            "for k in range(20000): _out('feedback line %d' % k)\n"
            "print('still here', file=sys.stderr); sys.exit(3)")
    proc = subprocess.run(f"'{python_exe}' -c \"{code}\" | head -2", shell=True, capture_output=True, text=True,
                          timeout=120)
    assert proc.stdout.splitlines() == ["feedback line 0", "feedback line 1"]
    assert "still here" in proc.stderr and "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr


def test_feedback_lines_before_and_after_a_cancel():
    """After Ctrl-C the server's time left is the stop's: the line says the robot stops, and how far from the goal
    (it read "3.141 m to go, about 1.0 s left", two targets in one line). A feedback the server sent before it took
    the cancel still has the way to the goal's time: it was printed as the stop's ("the stop over in about 23.2 s",
    then "about 0.8 s"); the server's ``stopping`` tells them apart."""
    from mrnav_msgs.action import NavigateToPose
    from mrnav_planner.goal import feedback_line

    f = NavigateToPose.Feedback()
    f.current_pose.pose.position.x, f.current_pose.pose.position.y = 1.5, 2.25
    f.current_pose.pose.orientation.z, f.current_pose.pose.orientation.w = math.sin(0.25), math.cos(0.25)
    f.distance_remaining, f.estimated_time_remaining, f.navigation_time = 3.1414, 1.04, 12.0
    going = ("feedback: robot1 at (1.500, 2.250) m heading 0.50 rad, 3.141 m to go, "
             "about 1.0 s left (t = 12.0 s since accepted)")
    assert feedback_line("robot1", f) == going
    # the cancel sent, this feedback sent before the server took it: the way to the goal's, marked so
    assert feedback_line("robot1", f, canceling=True) == going + " (sent before the server took the cancel)"
    f.stopping = True
    assert feedback_line("robot1", f, canceling=True) == feedback_line("robot1", f) == (
        "feedback: robot1 at (1.500, 2.250) m heading 0.50 rad, stopping (canceled) 3.141 m from the goal, the stop "
        "over in about 1.0 s")
    f.stopping = False
    # a robot turning in place: the same position, another heading (it looked stuck without it)
    f.current_pose.pose.orientation.z, f.current_pose.pose.orientation.w = math.sin(-1.2), math.cos(-1.2)
    assert "at (1.500, 2.250) m heading -2.40 rad, 3.141 m to go" in feedback_line("robot1", f)
    f.current_pose.pose.orientation.z, f.current_pose.pose.orientation.w = math.sin(1.7), math.cos(1.7)  # w < 0
    assert "heading -2.88 rad" in feedback_line("robot1", f)  # 3.4 rad, within (-pi, pi]
    # before the server has planned the stop it sends no time (-1): not the old plan's time to the goal (47.5 s)
    f.estimated_time_remaining, f.stopping = -1.0, True
    assert feedback_line("robot1", f, canceling=True).endswith("3.141 m from the goal, the stop being planned")


def test_a_robot_name_rclpy_cannot_take_and_a_bad_ros_domain_id_are_bad_arguments(monkeypatch, capsys):
    """Exit 2 with the value named, before any ROS: ``--robot ''``, ``'robot 1'`` and ``1robot`` made rclpy raise on
    the action's name (a ValueError traceback, exit 1), ``ROS_DOMAIN_ID=abc`` int()'s traceback, and
    ``ROS_DOMAIN_ID=300`` Fast DDS's port errors and exit 1."""
    from mrnav_planner.goal import main

    for name in ("", "robot 1", "1robot", "a-b"):
        assert main(["--robot", name, "1", "2", "--domain-id", "201"]) == 2
        assert f"--robot {name!r} is not a robot name" in capsys.readouterr().err
    for value in ("abc", "300", "-1"):
        monkeypatch.setenv("ROS_DOMAIN_ID", value)
        assert main(["--robot", "robot1", "1", "2"]) == 2
        assert f"ROS_DOMAIN_ID={value}: must be an integer in 0..232" in capsys.readouterr().err
    # --domain-id wins over the environment's value, as before
    from mrnav_planner.goal import parse_args

    assert parse_args(["--robot", "/robot1/", "1", "2", "--domain-id", "201"]).domain_id == 201


def test_a_second_ctrl_c_while_the_robot_stops_says_the_cancel_was_sent(capsys):
    """Ctrl-C sends the cancel and waits for the stop; a second Ctrl-C then reached main's handler, which said
    "interrupted before the goal was accepted: nothing to cancel" of a goal accepted and canceled."""
    import argparse

    from mrnav_planner.goal import EXIT_NOT_REACHED, _send

    class Handle:
        accepted = True
        canceled = 0

        def get_result_async(self):
            return _Pending()

        def cancel_goal_async(self):
            Handle.canceled += 1
            return _Pending()

    class Client:
        def server_is_ready(self):
            return True

        def send_goal_async(self, goal, feedback_callback=None):
            return _Done(Handle())

    class CtrlC:  # every wait is interrupted: Ctrl-C while following the goal, again while it stops
        def spin_once(self, timeout_sec=None):
            raise KeyboardInterrupt

    args = argparse.Namespace(robot="robot1", x=1.0, y=6.0, yaw=None, no_wait=False, timeout=1.0)
    try:
        code = _send(args, CtrlC(), Client(), "/robot1/navigate_to_pose", 201)
    except KeyboardInterrupt:  # (not raised on: pytest would take it for the user's Ctrl-C and stop the session)
        code = "KeyboardInterrupt escaped to main"
    assert code == EXIT_NOT_REACHED, code
    assert Handle.canceled == 1
    err = capsys.readouterr().err
    assert "interrupted again: the cancel of robot1's goal was sent" in err and "nothing to cancel" not in err, err


def test_a_goal_whose_action_server_goes_away_ends_the_command_with_exit_1(monkeypatch, capsys):
    """The graph ended (Ctrl-C, its --timeout) while the command waited for the goal's result: it waited for ever."""
    import argparse

    import mrnav_planner.goal as goal_module

    monkeypatch.setattr(goal_module, "SERVER_GONE_S", 0.0)

    class Handle:
        accepted = True

        def get_result_async(self):
            return _Pending()

    class Client:  # found, the goal accepted, then gone from the graph
        calls = 0

        def server_is_ready(self):
            Client.calls += 1
            return Client.calls == 1

        def send_goal_async(self, goal, feedback_callback=None):
            return _Done(Handle())

    class Executor:
        spins = 0

        def spin_once(self, timeout_sec=None):
            Executor.spins += 1
            if Executor.spins > 1000:
                raise RuntimeError("still waiting for the result of a goal whose server is gone")

    args = argparse.Namespace(robot="robot1", x=1.0, y=6.0, yaw=None, no_wait=False, timeout=1.0)
    assert goal_module._send(args, Executor(), Client(), "/robot1/navigate_to_pose", 201) == goal_module.EXIT_NOT_REACHED
    err = capsys.readouterr().err
    assert "the action server /robot1/navigate_to_pose went away before robot1's goal ended" in err, err

    # gone before it answered the goal: no such server any more, exit 3
    Client.calls, Executor.spins = 0, 0
    Client.send_goal_async = lambda self, goal, feedback_callback=None: _Pending()
    assert goal_module._send(args, Executor(), Client(), "/robot1/navigate_to_pose", 201) == goal_module.EXIT_NO_SERVER
    assert "went away before it answered robot1's goal" in capsys.readouterr().err


class _Pending:
    """A future that never completes."""

    def done(self):
        return False


class _Done:
    """A future completed with ``value``."""

    def __init__(self, value):
        self.value = value

    def done(self):
        return True

    def result(self):
        return self.value
