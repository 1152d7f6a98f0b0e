"""The oracle of the floor audit (mrnav_controller.evaluation.oracle): same draws as the simulator, an exact robot
model, the strict start floor, and what knowing the future noise buys (pure, no ROS)."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_controller.evaluation.oracle import OracleConfig, _Model, actuator_draws, simulate_oracle, start_floor
from mrnav_sim.sim.disturbances import NONE, Actuators, Disturbances
from mrnav_sim.model.kinematics import RobotParams, step, wrap_angle

T = 0.1
P = RobotParams()


def arc(n=60, speed=0.4):
    """A left-turning arc (K, 2) [m] at ``speed`` [m/s], started at full speed."""
    s = speed * T * np.arange(n)
    return np.column_stack([np.sin(s), 1.0 - np.cos(s)])


def test_actuator_draws_are_the_ones_the_simulator_meets():
    profile = Disturbances(seed=3, wheel_noise=0.05, command_drop_probability=0.3)
    drops, noise = actuator_draws(profile, 40)
    act = Actuators.from_config(profile, 1, T)
    cmds = 0.2 + 0.01 * np.arange(40)                      # a distinct command every step
    held = np.zeros(2)                                     # nothing received before the first command
    assert 3 < drops.sum() < 30
    for j, c in enumerate(cmds):
        ground = act.apply(np.array([[c, c + 0.05]]))[0]
        if not drops[j]:
            held = np.array([c, c + 0.05])
        np.testing.assert_allclose(ground, held * (1.0 + 0.05 * noise[j]), rtol=1e-12)


@pytest.mark.parametrize("kind", ["informed", "clairvoyant"])
def test_oracle_tracks_an_ideal_robot_exactly(kind):
    run = simulate_oracle(arc(), T, P, NONE, kind)
    assert np.max(np.abs(run.errors)) < 1e-6


def test_oracle_model_of_lag_latency_and_bias_is_the_simulators():
    # Without noise and drops the informed oracle knows everything: after the start (the robot cannot move during
    # the latency step, then the lag) it tracks exactly; a model differing from the simulator's would not.
    profile = Disturbances(seed=1, actuator_time_constant_s=0.1, wheel_slip_bias=(0.02, -0.02), command_latency_steps=1)
    xy = arc()
    run = simulate_oracle(xy, T, P, profile, "informed")
    pos = np.hypot(run.errors[:, 0], run.errors[:, 1])
    assert pos[1] == pytest.approx(start_floor(xy, profile), rel=1e-9)    # the strict floor, met with equality
    assert start_floor(xy, profile) == pytest.approx(0.4 * T, rel=1e-3)
    assert np.all(np.diff(pos[12:]) < 0) and pos[-1] < 1e-4              # then only the start's error, decaying
    assert np.max(np.abs(run.errors[12:, 2])) < 1e-3
    assert np.max(np.abs(run.commands)) <= P.max_wheel_speed + 1e-12


def test_oracle_rollout_is_the_simulators_step_for_step():
    profile = Disturbances(seed=2, actuator_time_constant_s=0.1, wheel_accel_limit_mps2=2.0, wheel_noise=0.05,
                           wheel_slip_bias=(0.02, -0.01))
    rng = np.random.default_rng(0)
    targets = rng.uniform(-1.0, 1.0, (30, 2))
    _, noise = actuator_draws(profile, 30)
    act = Actuators.from_config(profile, 1, T)
    pose, truth = np.array([0.5, -0.2, 0.3]), np.zeros((30, 3))
    for j, u in enumerate(targets):
        pose = step(pose, act.apply(u[None, :])[0], T, P)
        truth[j] = pose
    out = np.zeros((30, 3))
    _Model(profile, P, T).rollout((0.5, -0.2, 0.3), (0.0, 0.0), [tuple(u) for u in targets], noise, out)
    out[:, 2] = wrap_angle(out[:, 2])
    np.testing.assert_allclose(out, truth, atol=1e-12)


def test_knowing_the_future_noise_beats_any_reaction_to_it():
    profile = Disturbances(seed=5, actuator_time_constant_s=0.1, wheel_noise=0.05, command_latency_steps=1,
                           command_drop_probability=0.02)
    xy = arc(80, 0.6)
    informed = simulate_oracle(xy, T, P, profile, "informed")
    clairvoyant = simulate_oracle(xy, T, P, profile, "clairvoyant")
    yaw_i, yaw_c = (np.max(np.abs(r.errors[10:, 2])) for r in (informed, clairvoyant))
    # The noise turns a 0.6 m/s robot by ~0.02 rad per step: the informed oracle reacts one latency step and a lag
    # later, the clairvoyant cancels it before it happens.
    assert yaw_i > 0.02
    assert yaw_c < 0.3 * yaw_i
    for r in (informed, clairvoyant):
        assert np.max(np.hypot(r.errors[1, 0], r.errors[1, 1])) == pytest.approx(start_floor(xy, profile))


def test_unknown_oracle_is_refused():
    with pytest.raises(ValueError, match="unknown oracle"):
        simulate_oracle(arc(), T, P, NONE, "prophet", OracleConfig())
