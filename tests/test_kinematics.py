"""Closed-form tests of the robot model (paper Eqs. 1 to 3, REP 103 heading) and its inverse."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.kinematics import (RobotParams, body_velocity, inverse, reference_wheel_speeds, saturate, step,
                                  wheel_speeds_from_body, wrap_angle)

P = RobotParams(wheel_base=0.2, wheel_radius=0.075, max_wheel_speed=1.0)
T = 0.1


def paper_step(state, wheels, dt, l):
    """Eqs. 1 to 3 exactly as printed: theta(j) = (V_left - V_right) T / l + theta(j-1) (clockwise)."""
    x, y, th = state
    vl, vr = wheels
    th_new = (vl - vr) * dt / l + th
    return np.array([0.5 * (vl + vr) * math.cos(th_new) * dt + x, 0.5 * (vl + vr) * math.sin(th_new) * dt + y, th_new])


def test_straight_line_moves_v_t_along_heading():
    # Equal wheels 0.4 m/s, heading 30 deg: each step moves 0.4 * 0.1 = 0.04 m along (cos30, sin30).
    state = np.array([1.0, 2.0, math.radians(30)])
    for _ in range(10):
        state = step(state, np.array([0.4, 0.4]), T, P)
    assert state[0] == pytest.approx(1.0 + 0.4 * math.cos(math.radians(30)), abs=1e-12)
    assert state[1] == pytest.approx(2.0 + 0.4 * math.sin(math.radians(30)), abs=1e-12)
    assert state[2] == pytest.approx(math.radians(30), abs=1e-12)


def test_spin_in_place_right_wheel_faster_turns_left():
    # v_l = -0.1, v_r = +0.1: omega = 0.2 / 0.2 = 1 rad/s, v = 0; after 5 steps theta = +0.5 rad (CCW, REP 103).
    state = np.array([0.5, 0.5, 0.0])
    for _ in range(5):
        state = step(state, np.array([-0.1, 0.1]), T, P)
    np.testing.assert_allclose(state, [0.5, 0.5, 0.5], atol=1e-12)


def test_constant_arc_lies_on_closed_form_circle():
    # Discrete Eqs. 1-3 with constant v, omega: theta_j = theta_0 + j*phi (phi = omega T) and
    # p_j = p_0 + v T sum_{i=1..j} (cos theta_i, sin theta_i). Summing the geometric series gives points on the
    # circle of radius R' = v T / (2 sin(phi / 2)) centred at
    # c = p_0 + R' (-sin(theta_0 + phi/2), cos(theta_0 + phi/2)).
    v, omega = 0.3, 0.5
    wheels = wheel_speeds_from_body(v, omega, P)
    np.testing.assert_allclose(wheels, [0.3 - 0.05, 0.3 + 0.05])
    phi = omega * T
    theta0 = 0.3
    p0 = np.array([2.0, 1.0])
    radius = v * T / (2 * math.sin(phi / 2))
    center = p0 + radius * np.array([-math.sin(theta0 + phi / 2), math.cos(theta0 + phi / 2)])
    state = np.array([p0[0], p0[1], theta0])
    for j in range(1, 200):
        state = step(state, wheels, T, P)
        assert np.hypot(*(state[:2] - center)) == pytest.approx(radius, abs=1e-9)
        assert state[2] == pytest.approx(wrap_angle(theta0 + j * phi), abs=1e-9)


def test_vectorised_over_robots_matches_single_steps():
    rng = np.random.default_rng(0)
    states = rng.uniform(-3, 3, size=(50, 3))
    wheels = rng.uniform(-0.9, 0.9, size=(50, 2))
    batch = step(states, wheels, T, P)
    for i in range(50):
        np.testing.assert_allclose(batch[i], step(states[i], wheels[i], T, P), atol=1e-15)


def test_mirroring_maps_rep103_onto_paper_convention():
    # Mirror (y -> -y, theta -> -theta) of a REP 103 trajectory equals the paper-convention trajectory
    # driven by the same wheel speeds from the mirrored start.
    rng = np.random.default_rng(1)
    ours = np.array([1.0, 2.0, 0.4])
    paper = ours * np.array([1, -1, -1])
    for _ in range(100):
        wheels = rng.uniform(-0.8, 0.8, size=2)
        ours = step(ours, wheels, T, P)
        paper = paper_step(paper, wheels, T, P.wheel_base)
        np.testing.assert_allclose(ours[:2] * [1, -1], paper[:2], atol=1e-9)
        assert wrap_angle(-ours[2] - paper[2]) == pytest.approx(0.0, abs=1e-9)


def test_saturation_scales_both_wheels_and_keeps_curvature():
    limited, sat = saturate(np.array([[2.0, 1.0], [0.5, -0.5], [-3.0, 1.5]]), 1.0)
    np.testing.assert_allclose(limited, [[1.0, 0.5], [0.5, -0.5], [-1.0, 0.5]])
    np.testing.assert_array_equal(sat, [True, False, True])
    # Same curvature omega / v before and after for the first robot.
    v0, w0 = body_velocity(np.array([2.0, 1.0]), P)
    v1, w1 = body_velocity(limited[0], P)
    assert w0 / v0 == pytest.approx(w1 / v1)
    # The step applies the saturated speeds: 2 m/s straight for 1 s covers only 1 m.
    state = np.zeros(3)
    for _ in range(10):
        state = step(state, np.array([2.0, 2.0]), T, P)
    assert state[0] == pytest.approx(1.0)


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan"), float("inf")])
def test_bad_dt_is_refused(dt):
    with pytest.raises(ValueError, match="dt"):
        step(np.zeros(3), np.zeros(2), dt, P)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_inputs_are_refused(bad):
    with pytest.raises(ValueError, match="NaN or infinite"):
        step(np.array([0.0, bad, 0.0]), np.zeros(2), T, P)
    with pytest.raises(ValueError, match="NaN or infinite"):
        step(np.zeros(3), np.array([bad, 0.0]), T, P)


def test_tiny_dt_is_accepted_and_nearly_static():
    state = step(np.zeros(3), np.array([1.0, 1.0]), 1e-9, P)
    assert state[0] == pytest.approx(1e-9)


def test_shape_mismatch_is_refused():
    with pytest.raises(ValueError, match="robots"):
        step(np.zeros((3, 3)), np.zeros((2, 2)), T, P)


def test_robot_params_validation():
    with pytest.raises(ValueError, match="wheel_base"):
        RobotParams(wheel_base=0.0)
    with pytest.raises(ValueError, match="max_wheel_speed"):
        RobotParams(max_wheel_speed=float("nan"))


def test_inverse_then_forward_reproduces_reference():
    # A reference made by the model itself from random wheel speeds: inverse + step must land on every sample.
    rng = np.random.default_rng(2)
    ref = [np.array([0.5, 0.5, 0.1])]
    for _ in range(300):
        ref.append(step(ref[-1], rng.uniform(-0.9, 0.9, size=2), T, P))
    ref = np.array(ref)
    wheels = inverse(ref[:-1], ref[1:], T, P)
    replay = step(ref[:-1], wheels, T, P)
    np.testing.assert_allclose(replay[:, :2], ref[1:, :2], atol=1e-9)
    assert np.max(np.abs(wrap_angle(replay[:, 2] - ref[1:, 2]))) < 1e-9


def test_reference_wheel_speeds_follow_xy_samples_exactly():
    # Positions on a circle of radius 1 m at 0.2 m/s; the chord headings make the model hit every sample.
    t = np.arange(0, 20, T)
    xy = np.column_stack([np.cos(0.2 * t), np.sin(0.2 * t)])
    poses, wheels = reference_wheel_speeds(xy, T, P)
    state = poses[0]
    for k in range(len(wheels)):
        state = step(state, wheels[k], T, P)
        np.testing.assert_allclose(state[:2], xy[k + 1], atol=1e-9)
    # Chord speed of a 1 m circle at 0.2 rad/s: v = 2 sin(0.01) / 0.1, omega = 0.2 rad/s.
    v, omega = body_velocity(wheels[5], P)
    assert v == pytest.approx(2 * math.sin(0.01) / T, rel=1e-9)
    assert omega == pytest.approx(0.2, rel=1e-9)


def _chord_headings_one_by_one(xy, initial_yaw):
    """The chord headings of :func:`reference_wheel_speeds` sample by sample (a stop keeps the last heading)."""
    d = np.diff(xy, axis=0)
    chord = np.arctan2(d[:, 1], d[:, 0])  # (math.atan2 may round differently from numpy's vector loop)
    yaw = [initial_yaw]
    for k in range(1, len(xy)):
        yaw.append(chord[k - 1] if np.hypot(*d[k - 1]) > 1e-12 else yaw[-1])
    return np.unwrap(np.array(yaw))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reference_headings_through_stops_equal_the_sample_by_sample_rule(seed):
    # Random walks with stops (repeated samples) at the start, in the middle and at the end.
    rng = np.random.default_rng(seed)
    xy = np.cumsum(rng.normal(0.0, 0.05, (300, 2)), axis=0)
    for k in rng.choice(np.arange(1, 300), 80, replace=False):
        xy[k] = xy[k - 1]
    xy[:5] = xy[0]
    xy[-5:] = xy[-6]
    for initial in (None, 0.7):
        poses, _ = reference_wheel_speeds(xy, T, P, initial_yaw=initial)
        first = float(poses[0, 2])
        expected = _chord_headings_one_by_one(xy, first)
        assert np.array_equal(poses[:, 2], wrap_angle(expected))
