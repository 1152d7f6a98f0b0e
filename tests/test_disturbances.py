"""Disturbance core (pure, no ROS): each disturbance changes what it should, the section is validated."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml

from mrnav_sim.sim.disturbances import (NONE, Actuators, Disturbances, OdomDrift, OdomNoise, Odometry, drift_of,
                                    active_keys, load_disturbances, parse_disturbances)
from mrnav_sim.sim.fleet import FleetSimulator
from mrnav_sim.model.kinematics import RobotParams
from mrnav_sim.model.scenario import ScenarioError, parse_scenario
from conftest import CONFIG

T = 0.1
P = RobotParams()
ISSUE_EXAMPLE = """
disturbances:
  seed: 7
  actuator_time_constant_s: 0.1
  wheel_accel_limit_mps2: 2.0
  wheel_noise: 0.05
  wheel_slip_bias: [0.02, -0.01]
  command_latency_steps: 1
  command_drop_probability: 0.01
  odom_drift: {position_m_per_sqrt_s: 0.002, yaw_rad_per_sqrt_s: 0.001}
  odom_noise: {position_m: 0.002, yaw_rad: 0.002}
  correction_period_s: 5.0
"""


def scenario_doc(**extra):
    return {"name": "s", "workspace": {"xmin": 0.0, "ymin": 0.0, "xmax": 5.0, "ymax": 5.0},
            "robots": [{"name": "a", "start": [1.0, 1.0], "goal": [4.0, 4.0]}], **extra}


# --------------------------------------------------------------------------- the section
def test_issue_example_section_parses_into_every_value(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(ISSUE_EXAMPLE)
    cfg = load_disturbances(str(path))
    assert cfg == Disturbances(seed=7, actuator_time_constant_s=0.1, wheel_accel_limit_mps2=2.0, wheel_noise=0.05,
                               wheel_slip_bias=(0.02, -0.01), command_latency_steps=1, command_drop_probability=0.01,
                               odom_drift=OdomDrift(0.002, 0.001), odom_noise=OdomNoise(0.002, 0.002),
                               correction_period_s=5.0)
    assert cfg.active and cfg.actuation_active and cfg.odometry_active
    sc = parse_scenario(scenario_doc(**yaml.safe_load(ISSUE_EXAMPLE)))
    assert sc.disturbances == cfg


@pytest.mark.parametrize("text, message", [
    ("", "it holds no disturbance"),
    ("disturbances:\n", "it holds no disturbance"),
    ("disturbances: {}\n", "it holds no disturbance"),
    ("disturbances: {wheel_noise: 0.05}\nextra: 1\n", "unknown top-level key(s) extra beside 'disturbances'"),
    ("name: s\nworkspace: {xmin: 0, ymin: 0, xmax: 5, ymax: 5}\nrobots: []\n",
     "it is a scenario (workspace, robots) with no 'disturbances:' section"),
])
def test_a_profile_file_that_asks_for_nothing_or_holds_more_is_refused(tmp_path, text, message):
    """``--disturbances FILE`` names a profile: an empty one ran silently without any disturbance, and a second
    top-level key was reported as the unknown key 'disturbances'."""
    path = tmp_path / "d.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(message)):
        load_disturbances(str(path))
    path.write_text("wheel_noise: 0.05\n")  # the section's keys directly are a profile too
    assert load_disturbances(str(path)).wheel_noise == 0.05


def test_everything_is_off_by_default():
    assert not NONE.active
    assert parse_scenario(scenario_doc()).disturbances == NONE
    assert parse_scenario(scenario_doc(disturbances={})).disturbances == NONE


@pytest.mark.parametrize("section, message", [
    ({"wheel_noise": -0.1}, "disturbances.wheel_noise: must be in [0, 0.5], got -0.1"),
    ({"actuator_time_constant_s": "fast"}, "disturbances.actuator_time_constant_s: must be a finite number"),
    ({"command_latency_steps": 1.5}, "disturbances.command_latency_steps: must be an integer in [0, 50]"),
    ({"command_latency_steps": 1000000000}, "disturbances.command_latency_steps: must be an integer in [0, 50]"),
    ({"command_drop_probability": 1.0}, "disturbances.command_drop_probability: must be in [0, 0.99], got 1"),
    ({"wheel_noise": 5}, "disturbances.wheel_noise: must be in [0, 0.5], got 5 (percent given for a fraction? 5 % is "
                         "0.05)"),
    ({"command_drop_probability": 2}, "disturbances.command_drop_probability: must be in [0, 0.99], got 2 (percent "
                                      "given for a fraction? 2 % is 0.02)"),
    ({"wheel_slip_bias": [2, -2]}, "disturbances.wheel_slip_bias: fractions must lie in [-0.5, 0.5], got [2, -2] "
                                   "(percent given for fractions? 2 % is 0.02)"),
    ({"wheel_slip_bias": [0.02]}, "disturbances.wheel_slip_bias: must be a list [left, right]"),
    ({"odom_drift": {"position_m_per_sqrt_s": -1}}, "disturbances.odom_drift.position_m_per_sqrt_s: must be >= 0"),
    ({"odom_noise": {"yaw": 0.1}}, "disturbances.odom_noise: unknown key 'yaw'"),
    ({"slip": 0.1}, "disturbances: unknown key 'slip'"),
    ({"seed": -3}, "disturbances.seed: must be an integer >= 0"),
])
def test_bad_values_are_refused_naming_the_key(section, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(scenario_doc(disturbances=section))
    assert any(p.startswith(message) for p in info.value.problems), info.value.problems


def test_every_bad_key_is_reported_at_once():
    cfg, problems = parse_disturbances({"wheel_noise": 2, "correction_period_s": -1, "extra": 1})
    assert cfg is None and len(problems) == 3


def test_section_round_trips_through_as_dict():
    cfg = yaml.safe_load(ISSUE_EXAMPLE)["disturbances"]
    parsed, _ = parse_disturbances(cfg)
    again, problems = parse_disturbances(parsed.as_dict())
    assert again == parsed and not problems


# --------------------------------------------------------------------------- actuators
def drive(act: Actuators, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wheel (encoder) and ground speeds for a (K, 2) command sequence of one robot."""
    wheels, ground = [], []
    for cmd in commands:
        ground.append(act.apply(cmd[None, :])[0])
        wheels.append(act.wheels[0].copy())
    return np.array(wheels), np.array(ground)


def test_lag_reaches_63_percent_of_a_step_after_one_time_constant():
    for tau in (0.1, 0.5, 1.0):
        wheels, _ = drive(Actuators(1, T, time_constant=tau), np.ones((40, 2)))
        n = round(tau / T)  # steps in one time constant; wheels[n - 1] is the speed during step n
        assert wheels[n - 1, 0] == pytest.approx(1.0 - math.exp(-1.0), abs=1e-12)
        assert np.all(np.diff(wheels[:, 0]) >= 0)  # monotonic, no overshoot
        assert wheels[2 * n - 1, 0] == pytest.approx(1.0 - math.exp(-2.0), abs=1e-12)


def test_no_lag_applies_the_command_at_once():
    wheels, ground = drive(Actuators(1, T), np.array([[0.3, 0.5], [0.1, -0.2]]))
    np.testing.assert_array_equal(wheels, [[0.3, 0.5], [0.1, -0.2]])
    np.testing.assert_array_equal(ground, wheels)


def test_acceleration_limit_caps_the_change_per_step():
    wheels, _ = drive(Actuators(1, T, accel_limit=2.0), np.ones((10, 2)))
    np.testing.assert_allclose(wheels[:5, 0], 0.2 * np.arange(1, 6))
    np.testing.assert_allclose(wheels[5:, 0], 1.0)


@pytest.mark.parametrize("latency", [1, 2, 4])
def test_latency_shifts_the_commands_by_k_steps(latency):
    cmds = np.random.default_rng(3).uniform(-0.5, 0.5, (30, 2))
    wheels, _ = drive(Actuators(1, T, latency=latency), cmds)
    np.testing.assert_array_equal(wheels[:latency], 0.0)
    np.testing.assert_array_equal(wheels[latency:], cmds[:-latency])


def test_dropped_commands_hold_the_last_one_received():
    cmds = np.column_stack([np.arange(1, 201), np.arange(1, 201)]) / 1000.0
    wheels, _ = drive(Actuators(1, T, drop=0.3, rng=np.random.default_rng(5)), cmds)
    held = wheels[:, 0] != cmds[:, 0]
    assert 0.2 < held.mean() < 0.4
    for k in np.flatnonzero(held):
        assert wheels[k, 0] == (wheels[k - 1, 0] if k else 0.0)  # the previous command, never a new value


def test_slip_bias_and_noise_change_the_ground_speed_not_the_encoders():
    act = Actuators(1, T, noise=0.0, bias=(0.02, -0.02))
    wheels, ground = drive(act, np.full((3, 2), 0.5))
    np.testing.assert_allclose(ground, [[0.51, 0.49]] * 3)
    np.testing.assert_array_equal(wheels, 0.5)
    wheels, ground = drive(Actuators(1, T, noise=0.05, rng=np.random.default_rng(1)), np.full((4000, 2), 0.5))
    ratio = ground / wheels - 1.0
    assert np.std(ratio) == pytest.approx(0.05, rel=0.05)
    assert abs(np.mean(ratio)) < 0.005


def test_latency_delays_a_whole_fleet_trajectory_by_k_steps():
    cmds = np.random.default_rng(8).uniform(0.0, 0.6, (40, 2))

    def trajectory(d):
        fleet = FleetSimulator(["a"], np.zeros((1, 3)), P, T, watchdog_timeout=100.0, disturbances=d)
        out = [fleet.state[0].copy()]
        for c in cmds:
            fleet.advance(c[None, :])
            out.append(fleet.state[0].copy())
        return np.array(out)

    ideal = trajectory(NONE)
    late = trajectory(Disturbances(command_latency_steps=3))
    np.testing.assert_array_equal(late[:4], 0.0)
    np.testing.assert_allclose(late[3:], ideal[:-3], atol=1e-12)


# --------------------------------------------------------------------------- odometry
def test_drift_grows_like_a_random_walk_without_correction():
    n, sigma = 400, 0.01
    odo = Odometry(n, T, drift_position=sigma, rng=np.random.default_rng(2))
    true = np.zeros((n, 3))
    spread = {}
    for k in range(1, 1001):
        est = odo.observe(true)
        if k in (100, 1000):
            spread[k] = np.std(est[:, 0])
    assert spread[100] == pytest.approx(sigma * math.sqrt(10.0), rel=0.15)
    assert spread[1000] == pytest.approx(sigma * math.sqrt(100.0), rel=0.15)


def test_correction_resets_the_drift_and_keeps_it_bounded():
    n, sigma = 200, 0.01

    def largest(period):
        odo = Odometry(n, T, drift_position=sigma, drift_yaw=sigma, correction_period=period,
                       rng=np.random.default_rng(4))
        worst, at_fix = 0.0, []
        for k in range(1, 1001):
            est = odo.observe(np.zeros((n, 3)))
            d, _ = drift_of(est, np.zeros((n, 3)))
            worst = max(worst, float(np.max(d)))
            if period and k % round(period / T) == 0:
                at_fix.append(float(np.max(d)))
        return worst, at_fix

    free, _ = largest(0.0)
    bounded, at_fix = largest(5.0)
    assert at_fix and max(at_fix) == 0.0  # a fix puts the estimate back on the true pose
    assert bounded < 0.4 * free
    # Over 5 s the walk spreads by sigma sqrt(5) per axis: the bound is a few of those, whatever the run length.
    assert bounded < 6 * sigma * math.sqrt(5.0)


def test_white_odometry_noise_does_not_accumulate():
    odo = Odometry(500, T, noise_position=0.002, noise_yaw=0.003, rng=np.random.default_rng(6))
    for _ in range(300):
        est = odo.observe(np.zeros((500, 3)))
    assert np.std(est[:, 0]) == pytest.approx(0.002, rel=0.15)
    assert np.std(est[:, 2]) == pytest.approx(0.003, rel=0.15)


def test_pose_variance_is_the_spread_of_the_estimate_and_restarts_at_a_fix():
    n, period = 4000, 2.0
    odo = Odometry(n, T, drift_position=0.01, drift_yaw=0.02, noise_position=0.003, noise_yaw=0.004,
                   correction_period=period, rng=np.random.default_rng(8))
    for k in range(1, 35):  # 3.4 s: 14 steps after the fix at 2 s
        est = odo.observe(np.zeros((n, 3)))
        if k == 19:
            before_fix = odo.pose_variance()
    var = odo.pose_variance()
    assert var.shape == (n, 3)
    np.testing.assert_allclose(var[0], [0.003 ** 2 + 1.4 * 0.01 ** 2, 0.003 ** 2 + 1.4 * 0.01 ** 2,
                                        0.004 ** 2 + 1.4 * 0.02 ** 2], rtol=1e-9)
    np.testing.assert_allclose(np.var(est, axis=0), var[0], rtol=0.1)  # what the estimates' spread is
    assert np.all(before_fix[0] > var[0])  # 1.9 s of walk then, 1.4 s now


def test_twist_variance_is_the_spread_of_the_encoders_twist_about_the_ground_motion():
    n, sigma = 20000, 0.05
    act = Actuators(n, T, noise=sigma, rng=np.random.default_rng(9))
    cmds = np.tile([0.2, 0.4], (n, 1))
    ground = act.apply(cmds)
    v_enc, w_enc = (act.wheels.sum(axis=1) / 2, (act.wheels[:, 1] - act.wheels[:, 0]) / P.wheel_base)
    v_gnd, w_gnd = (ground.sum(axis=1) / 2, (ground[:, 1] - ground[:, 0]) / P.wheel_base)
    var = act.twist_variance(P.wheel_base)
    assert var.shape == (n, 2)
    np.testing.assert_allclose(var[0], [sigma ** 2 * 0.2 / 4, sigma ** 2 * 0.2 / P.wheel_base ** 2], rtol=1e-12)
    np.testing.assert_allclose([np.var(v_gnd - v_enc), np.var(w_gnd - w_enc)], var[0], rtol=0.05)
    # the fleet's: the same, and None where no wheel is noisy (the slip bias alone is no spread)
    fleet = FleetSimulator(["a"], np.zeros((1, 3)), P, T, disturbances=Disturbances(seed=1, wheel_noise=sigma))
    fleet.advance(np.array([[0.2, 0.4]]))
    np.testing.assert_allclose(fleet.twist_variance(), var[:1], rtol=1e-12)
    biased = FleetSimulator(["a"], np.zeros((1, 3)), P, T, disturbances=Disturbances(seed=1, wheel_slip_bias=(0.02, 0.0)))
    assert biased.twist_variance() is None and FleetSimulator(["a"], np.zeros((1, 3)), P, T).twist_variance() is None


def test_fleet_keeps_the_true_pose_and_reports_the_estimate():
    d = Disturbances(seed=1, odom_drift=OdomDrift(0.01, 0.01))
    fleet = FleetSimulator(["a", "b"], np.zeros((2, 3)), P, T, disturbances=d)
    ideal = FleetSimulator(["a", "b"], np.zeros((2, 3)), P, T)
    for _ in range(50):
        fleet.advance(np.full((2, 2), 0.3))
        ideal.advance(np.full((2, 2), 0.3))
    np.testing.assert_allclose(fleet.state, ideal.state)  # drift never moves the robot
    assert np.all(np.hypot(*(fleet.estimate - fleet.state)[:, :2].T) > 0)
    assert ideal.estimate is ideal.state


def test_seed_makes_runs_repeatable_and_streams_independent():
    base = Disturbances(seed=3, wheel_noise=0.05)
    with_odom = Disturbances(seed=3, wheel_noise=0.05, odom_noise=OdomNoise(0.01, 0.0))
    runs = []
    for d in (base, base, with_odom):
        fleet = FleetSimulator(["a"], np.zeros((1, 3)), P, T, disturbances=d)
        for _ in range(30):
            fleet.advance(np.array([[0.4, 0.5]]))
        runs.append(fleet.state.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])  # odometry noise leaves the wheel-noise sequence alone


def test_active_keys_names_only_what_is_switched_on():
    """The launcher's "disturbances on (...)" note: a section of zeros (odometry exact) is not named."""
    realistic = load_disturbances(str(CONFIG / "disturbances" / "realistic.yaml")).as_dict()
    assert active_keys(realistic) == ["actuator_time_constant_s", "wheel_noise", "wheel_slip_bias",
                                      "command_latency_steps", "command_drop_probability"]
    assert active_keys(NONE.as_dict()) == []
    drift_only = Disturbances(seed=3, odom_drift=OdomDrift(yaw_rad_per_sqrt_s=0.001), wheel_slip_bias=(0.0, -0.01))
    assert active_keys(drift_only.as_dict()) == ["wheel_slip_bias", "odom_drift"]


def test_a_fix_period_shorter_than_half_a_step_still_fixes_every_step():
    # int(round(0.05 / 0.1)) was 0, "never": a more frequent fix turned the fix off and the drift grew unbounded
    for period, every in ((0.05, 1), (0.1, 1), (0.15, 2), (0.2, 2), (5.0, 50)):
        odo = Odometry(50, T, drift_position=0.05, correction_period=period, rng=np.random.default_rng(1))
        assert odo.fix_every == every, period
        for k in range(1, 2 * every + 1):
            est = odo.observe(np.zeros((50, 3)))
            if k % every == 0:
                assert np.all(est == 0.0), (period, k)  # a fix put the estimate back on the true pose


@pytest.mark.parametrize("section, message", [
    ({"odom_noise": {"position_m": 2.0, "yaw_rad": 0.002}},
     "disturbances.odom_noise.position_m: 2 m is more than 1 m for odometry (centimetres or millimetres given?)"),
    ({"odom_noise": {"position_m": 0.002, "yaw_rad": 45}},
     "disturbances.odom_noise.yaw_rad: 45 rad is more than 1 rad for odometry (degrees given?)"),
    ({"odom_drift": {"position_m_per_sqrt_s": 0.002, "yaw_rad_per_sqrt_s": 3}},
     "disturbances.odom_drift.yaw_rad_per_sqrt_s: 3 rad/sqrt(s) is more than 1 rad/sqrt(s) for odometry "
     "(degrees given?)"),
    ({"correction_period_s": 5000}, "disturbances.correction_period_s: 5000 s is more than 3600 s, too long between two "
     "fixes"),
    ({"wheel_accel_limit_mps2": 200}, "disturbances.wheel_accel_limit_mps2: 200 m/s^2 is more than 100 m/s^2"),
])
def test_odometry_and_fix_values_in_other_units_are_refused_with_a_hint(section, message):
    parsed, problems = parse_disturbances(section)
    assert parsed is None and len(problems) == 1 and problems[0].startswith(message), problems
