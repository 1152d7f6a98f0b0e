"""The actuator predictor: it predicts where the lagged, late robot will be and inverts the lag (pure)."""
from __future__ import annotations

import numpy as np
import pytest

from mrnav_controller.control.controllers import (KanayamaController, PredictiveController, TeacherController,
                                                  with_actuator_model)
from mrnav_controller.control.predictor import ActuatorPredictor, lag_gain
from mrnav_controller.evaluation.tracking import simulate
from mrnav_sim.model.kinematics import RobotParams, step
from mrnav_sim.sim.disturbances import Actuators, Disturbances

T = 0.1
P = RobotParams()


def _commands(n_steps: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(0.3 + 0.2 * rng.standard_normal((n_steps, 2)), -0.9, 0.9)


@pytest.mark.parametrize("tau, latency", [(0.0, 1), (0.1, 0), (0.1, 1), (0.15, 3)])
def test_prediction_is_where_the_simulated_actuators_take_the_robot(tau, latency):
    # Drive the simulator's actuator core (no noise) with arbitrary commands; at every sample the prediction
    # L steps ahead must be the pose and wheel speeds the robot really has L steps later.
    cmds = _commands(40)
    act = Actuators(1, T, time_constant=tau, latency=latency)
    pred = ActuatorPredictor(1, P, T, tau, latency)
    poses, wheels, predicted = [np.array([1.0, 2.0, 0.3])], [np.zeros(2)], []
    ref, ref_speeds = np.array([0.0, 0.0, 0.5]), np.array([0.2, 0.25])
    for u in cmds:
        p, w, r = pred.predict(poses[-1], wheels[-1], ref, ref_speeds)
        predicted.append((p[0], w[0]))
        pred.sent_command(u[None, :])
        ground = act.apply(u[None, :])
        poses.append(step(poses[-1], ground[0], T, P))
        wheels.append(act.wheels[0].copy())
    for k in range(len(cmds) - latency):
        np.testing.assert_allclose(predicted[k][0], poses[k + latency], atol=1e-12)
        np.testing.assert_allclose(predicted[k][1], wheels[k + latency], atol=1e-12)
    # the reference is moved L steps with its speeds
    expected_ref = ref
    for _ in range(latency):
        expected_ref = step(expected_ref, ref_speeds, T, P)
    np.testing.assert_allclose(r[0], expected_ref, atol=1e-12)


def test_lag_inversion_reaches_the_desired_wheel_speeds_in_one_step():
    tau = 0.1
    pred = ActuatorPredictor(1, P, T, tau, 0)
    act = Actuators(1, T, time_constant=tau)
    act.apply(np.array([[0.2, 0.1]]))                       # wheels somewhere between rest and the command
    desired = np.array([[0.3, 0.35]])
    cmd, saturated = pred.invert(desired, act.wheels.copy())
    assert not saturated[0] and np.all(np.abs(cmd) > np.abs(desired))  # it asks more than it wants
    act.apply(cmd)
    np.testing.assert_allclose(act.wheels, desired, atol=1e-12)
    assert lag_gain(np.array([0.0, tau]), T) == pytest.approx([1.0, 1.0 - np.exp(-1.0)])


def test_without_lag_and_latency_the_predictor_changes_nothing():
    inner = KanayamaController(P)
    assert with_actuator_model(inner, P, T, None) is inner
    assert with_actuator_model(inner, P, T, Disturbances(wheel_noise=0.05)) is inner
    xy = np.column_stack([0.02 * np.arange(120), 0.3 * np.sin(0.03 * np.arange(120))])
    plain = simulate(xy, T, P, inner, initial_offset=(0.05, -0.05, 0.1))
    wrapped = simulate(xy, T, P, PredictiveController(inner, P, T, 0.0, 0), initial_offset=(0.05, -0.05, 0.1))
    np.testing.assert_array_equal(plain.commands, wrapped.commands)


def test_the_predictor_takes_the_lag_and_latency_out_of_the_tracking_error():
    # Behind the predictor, a law tracks a lagged, one-step-late robot after the start (the first step cannot
    # be helped: nothing moves the robot before the first command arrives) about as well as the ideal one.
    xy = np.column_stack([0.03 * np.arange(200), 0.4 * np.sin(0.04 * np.arange(200))])
    late = Disturbances(actuator_time_constant_s=0.1, command_latency_steps=1)
    teacher = TeacherController(P, 4.0, 0.1)

    def late_error(ctrl):
        run = simulate(xy, T, P, ctrl, disturbances=late)
        pos = np.hypot(*run.errors[:, :2].T)
        return pos[run.t >= 1.0].max(), pos.max()

    without, _ = late_error(teacher)
    with_pred, overall = late_error(with_actuator_model(teacher, P, T, late))
    first_step = np.hypot(*(xy[1] - xy[0]))
    assert with_pred < 0.1 * without
    assert overall == pytest.approx(first_step, rel=0.05)  # the largest error is the unavoidable first step


def test_track_runs_the_mernn_behind_the_predictor_of_the_disturbance_file(tmp_path):
    import json

    import yaml

    from mrnav_controller.evaluation.reference_csv import write_reference
    from mrnav_controller.evaluation.track import main as track_main

    ref = tmp_path / "ref.csv"
    write_reference(ref, np.column_stack([0.03 * np.arange(80), 0.3 * np.sin(0.04 * np.arange(80))]), T)
    section = tmp_path / "d.yaml"
    section.write_text(yaml.safe_dump({"disturbances": {"actuator_time_constant_s": 0.1, "command_latency_steps": 1}}))
    results = {}
    for name, extra in (("mernn", []), ("mernn off", ["--no-predictor"]), ("kanayama", ["--controller", "kanayama"])):
        out = tmp_path / f"{name}.json"
        assert track_main(["--reference", str(ref), "--out", str(out), "--disturbances", str(section), *extra]) == 0
        results[name] = json.loads(out.read_text())
    assert results["mernn"]["actuator_predictor"] is True
    assert results["mernn off"]["actuator_predictor"] is False
    assert results["kanayama"]["actuator_predictor"] is False  # the peer stays as published
    # the shipped model is trained behind the predictor: without it the same robot is tracked worse
    assert results["mernn"]["rms_error_position_m"] < results["mernn off"]["rms_error_position_m"]


def test_randomised_rollouts_behind_the_predictor_see_smaller_errors_and_keep_the_clean_paths():
    from mrnav_controller.training.dataset import DatasetConfig, random_references, rollout
    from mrnav_controller.training.randomisation import RandomisationConfig

    cfg = DatasetConfig(n_paths=30, steps=80, offset_fractions=(1.0, 0.0, 0.0), wheel_noise_max=0.0)
    refs = random_references(np.random.default_rng(3), cfg, P, T)
    # lag and latency only (noise-free), on every other path
    dr = dict(fraction=0.5, accel_limit_fraction=0.0, wheel_noise=(0.0, 0.0), slip_bias=0.0,
              drop_probability_max=0.0, odom_noise_position_m=0.0, odom_noise_yaw_rad=0.0)
    runs = {on: rollout(refs, np.random.default_rng(4), cfg, P, T, 4.0, 0.1,
                        randomisation=RandomisationConfig(**dr, predictor=on), rng_dr=np.random.default_rng(5))
            for on in (False, True)}
    # errors after the first second (before that a path starting at speed is behind by its latency)
    err = {on: np.max(np.abs(r.features[:, 10:, 2:4]), axis=(1, 2)) for on, r in runs.items()}
    clean = err[False] < 1e-9                     # the ideal-robot paths (the teacher is exact there)
    assert 0 < np.count_nonzero(clean) < len(clean)
    np.testing.assert_array_equal(runs[True].features[clean], runs[False].features[clean])
    late = ~clean
    assert np.max(err[True][late]) < 0.2 * np.max(err[False][late])


def test_the_reference_of_the_step_the_command_acts_in_removes_the_latency_at_speed_changes():
    # A reference that stops for a second and starts again (abrupt speed changes, as velocity tuning's waits):
    # behind the predictor with the reference of sample k + L (command_at) the teacher tracks the lagged,
    # late robot exactly; with the reference moved at the speeds of sample k it lags at
    # every change of speed.
    from mrnav_controller.control.controllers import command_at, reference_ahead

    s = np.concatenate([np.zeros(3), 0.03 * np.arange(1, 30), np.full(10, 0.87), 0.87 + 0.03 * np.arange(1, 31)])
    xy = np.column_stack([s, 0.3 * np.sin(s)])                     # from rest: no unavoidable first step
    late = Disturbances(actuator_time_constant_s=0.1, command_latency_steps=1)
    teacher = with_actuator_model(TeacherController(P, 4.0, 0.1), P, T, late)
    assert teacher.preview_steps == 1
    previewed = simulate(xy, T, P, teacher, disturbances=late)
    assert np.hypot(*previewed.errors[:, :2].T).max() < 1e-9
    assert np.max(np.abs(previewed.errors[:, 2])) < 1e-9

    class Stale:                                                    # the same controller, no preview offered
        name = "stale"
        reset, command = teacher.reset, teacher.command

    stale = simulate(xy, T, P, Stale(), disturbances=late)
    assert np.hypot(*stale.errors[:, :2].T).max() > 1e-3
    # past the end of the reference: its last pose, at rest
    poses, speeds = previewed.ref_poses, np.diff(previewed.ref_poses[:, :2], axis=0)
    p, v = reference_ahead(poses, speeds, poses.shape[0] - 2, 1)
    np.testing.assert_array_equal(p, poses[-1])
    np.testing.assert_array_equal(v, [0.0, 0.0])
    assert command_at(KanayamaController(P), 0, poses[0], poses, speeds, np.zeros(2))[0].shape == (2,)
