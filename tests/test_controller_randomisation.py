"""Training data of the shipped model: stop-and-go references, domain randomisation, determinism (pure)."""
from __future__ import annotations

import json

import numpy as np
import yaml

from mrnav_controller.training.dataset import DatasetConfig, random_references, rollout, stop_and_go
from mrnav_controller.network.model_file import load_model
from mrnav_controller.training.randomisation import RandomisationConfig, sample_robots
from mrnav_controller.training.train import main as train_main
from mrnav_sim.model.kinematics import RobotParams

T = 0.1
P = RobotParams()


def test_stop_and_go_waits_and_never_speeds_up():
    rng = np.random.default_rng(0)
    cfg = DatasetConfig(steps=300)
    xy = random_references(rng, cfg, P, T, 1)[0]
    timed = stop_and_go(xy, np.random.default_rng(1), cfg, T)
    assert timed.shape == xy.shape
    np.testing.assert_array_equal(timed[0], xy[0])
    step = np.hypot(*np.diff(timed, axis=0).T)
    assert np.count_nonzero(step == 0.0) >= 5  # waits: repeated samples
    assert np.max(step) <= np.max(np.hypot(*np.diff(xy, axis=0).T)) + 1e-12
    # Speed changes abruptly somewhere (a stop from motion within one step).
    assert np.any((step[:-1] > 0.01 * T) & (step[1:] == 0.0))


def test_randomised_paths_get_their_own_disturbances():
    cfg = RandomisationConfig(fraction=0.5)
    act, odo, disturbed = sample_robots(cfg, np.random.default_rng(2), 200, T, np.full(200, 0.01))
    assert 0.35 < disturbed.mean() < 0.65
    assert np.all(act.latency[~disturbed] == 0) and np.all(act.bias[~disturbed] == 0)
    assert np.all(act.noise[~disturbed] == 0.01)  # clean paths keep the dataset's wheel noise
    assert len(np.unique(act.latency[disturbed])) == 3 and np.all(np.abs(act.bias) <= 0.03)
    lag = act.lagged[disturbed]
    assert lag.mean() > 0.9 and not np.any(act.lagged[~disturbed])


def test_rollouts_under_randomisation_see_larger_errors():
    rng = np.random.default_rng(3)
    cfg = DatasetConfig(n_paths=40, steps=80, offset_fractions=(1.0, 0.0, 0.0), wheel_noise_max=0.0)
    refs = random_references(rng, cfg, P, T)
    clean = rollout(refs, np.random.default_rng(4), cfg, P, T, 2.0, 0.1)
    dr = rollout(refs, np.random.default_rng(4), cfg, P, T, 2.0, 0.1,
                 randomisation=RandomisationConfig(fraction=1.0), rng_dr=np.random.default_rng(5))
    err_clean = np.max(np.abs(clean.features[:, :, 2:4]))
    err_dr = np.max(np.abs(dr.features[:, :, 2:4]))
    assert err_clean < 1e-6 < 0.005 < err_dr  # the teacher is exact on an ideal robot, not on a disturbed one


def test_randomised_training_is_deterministic_and_differs_from_clean(tmp_path):
    doc = {"seed": 2, "dataset": {"n_paths": 8, "steps": 20, "planner_maps": 0, "stop_and_go_fraction": 0.5},
           "network": {"hidden": 4}, "training": {"epochs": 2, "batch_size": 4, "lbfgs_iterations": 0},
           "dagger": {"rounds": 1, "paths": 4, "epochs": 1}, "evaluation": {"paths": 1},
           "randomisation": {"fraction": 0.7}}
    cfg = tmp_path / "training.yaml"
    cfg.write_text(yaml.safe_dump(doc))
    for name, extra in (("a", []), ("b", []), ("clean", ["--no-randomisation"])):
        assert train_main(["--config", str(cfg), "--out", str(tmp_path / name / "m.json"), "--no-plots", *extra]) == 0
    a, b, clean = (load_model(tmp_path / n / "m.json") for n in ("a", "b", "clean"))
    np.testing.assert_array_equal(a.weights.UH, b.weights.UH)
    assert not np.array_equal(a.weights.UH, clean.weights.UH)
    settings = json.loads((tmp_path / "clean" / "m_report.json").read_text())["settings"]
    assert settings["randomisation"]["fraction"] == 0.0
    assert a.training["settings_sha256_16"] != clean.training["settings_sha256_16"]
