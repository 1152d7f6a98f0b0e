"""Model file: exact round trip, clear ModelError for missing / corrupt / mismatched files; the shipped model tracks."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mrnav_sim.model.kinematics import RobotParams
from mrnav_controller.control.controllers import FeedforwardController, MernnController
from mrnav_controller.network.features import feature_scales
from mrnav_controller.network.mernn import init_weights
from mrnav_controller.control.controllers import make_controller
from mrnav_controller.network.model_file import MernnModel, ModelError, default_model_path, load_model, save_model
from mrnav_controller.evaluation.paper_references import EQUATIONS, reference
from mrnav_controller.evaluation.tracking import metrics, simulate
from mrnav_controller.training.training_config import load_settings, parse_settings, settings_digest, settings_document

from conftest import CONFIG

P = RobotParams()


def small_model() -> MernnModel:
    w = init_weights(7, 4, 0.5, 0.5, np.random.default_rng(0))
    return MernnModel(weights=w, layout="ik", input_scale=feature_scales("ik", 1.0, 0.05, 0.5), input_clip=5.0,
                      wheel_base=0.2, max_wheel_speed=1.0, sample_time=0.1, training={"seed": 1})


def test_round_trip_is_exact(tmp_path):
    m = small_model()
    save_model(m, tmp_path / "m.json")
    back = load_model(tmp_path / "m.json", P, 0.1)
    for name in ("UH", "UC", "b_h", "VO", "b_o"):
        np.testing.assert_array_equal(getattr(back.weights, name), getattr(m.weights, name))
    assert back.layout == "ik" and back.training == {"seed": 1}


def _doc(tmp_path):
    save_model(small_model(), tmp_path / "m.json")
    return json.loads((tmp_path / "m.json").read_text())


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d.update(format="other"), "not a MERNN model file"),
    (lambda d: d.update(version=99), "unsupported model version 99"),
    (lambda d: d.pop("weights"), "section 'weights' is missing"),
    (lambda d: d["weights"].pop("VO"), "weights.VO is missing"),
    (lambda d: d["weights"].update(UH=[[1.0, 2.0]]), "weights.UH has shape (1, 2), expected (4, 7)"),
    (lambda d: d["weights"]["b_h"].__setitem__(0, "x"), "weights.b_h is not an array of numbers"),
    (lambda d: d["inputs"].update(layout="magic"), "inputs.layout 'magic' is unknown"),
    (lambda d: d["network"].update(alpha=1.5), "network.alpha must be a number in (0, 1)"),
    (lambda d: d["robot"].pop("sample_time"), "robot.sample_time must be a positive number"),
])
def test_corrupt_documents_raise_a_clear_model_error(tmp_path, mutate, message):
    doc = _doc(tmp_path)
    mutate(doc)
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ModelError) as info:
        load_model(tmp_path / "bad.json")
    assert message in str(info.value)
    assert "bad.json" in str(info.value)


def test_missing_unparsable_and_mismatched_files(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        load_model(tmp_path / "nope.json")
    (tmp_path / "junk.json").write_text("{ not json")
    with pytest.raises(ModelError, match="corrupt JSON at line 1"):
        load_model(tmp_path / "junk.json")
    (tmp_path / "deep.json").write_text('{"a": ' * 100000 + "1" + "}" * 100000)  # (a RecursionError escaped)
    with pytest.raises(ModelError, match="corrupt JSON: nested too deeply"):
        load_model(tmp_path / "deep.json")
    save_model(small_model(), tmp_path / "m.json")
    with pytest.raises(ModelError, match="trained for wheel_base = 0.2 but the robot has 0.3"):
        load_model(tmp_path / "m.json", RobotParams(wheel_base=0.3), 0.1)
    with pytest.raises(ModelError, match="trained for sample_time = 0.1 but the robot has 0.05"):
        load_model(tmp_path / "m.json", P, 0.05)
    # the robot is checked without a sample time too (a model given to make_controller was not checked at all)
    with pytest.raises(ModelError, match="trained for max_wheel_speed = 1 but the robot has 0.6"):
        load_model(tmp_path / "m.json", RobotParams(max_wheel_speed=0.6))
    with pytest.raises(ModelError, match="trained for wheel_base = 0.2 but the robot has 0.35"):
        make_controller("mernn", RobotParams(wheel_base=0.35), model=load_model(tmp_path / "m.json"))
    make_controller("mernn", P, model=load_model(tmp_path / "m.json"))  # (the robot it was trained for)


def test_shipped_model_loads_and_tracks_unseen_line_and_arc():
    assert default_model_path().is_file()
    model = load_model(None, P, 0.1)
    ctrl = MernnController(model)
    k = np.arange(301)
    # A straight line at 0.25 m/s heading 30 degrees, and a 0.8 m radius arc at 0.2 m/s (30 s each).
    line = 0.025 * k[:, None] * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)]) + np.array([1.0, 2.0])
    phi = 0.2 * 0.1 * k / 0.8
    arc = np.column_stack([0.8 * np.sin(phi), 0.8 * (1.0 - np.cos(phi))])
    # Bounds about 3x the shipped (domain-randomised) model's figures (measured: 0.076 cm clean, 0.041 cm 5 s
    # after the offset; the clean-trained model 3 to 5 times less clean error).
    for xy in (line, arc):
        m = metrics(simulate(xy, 0.1, P, ctrl))
        assert m["max_abs_error_x_m"] <= 0.0025 and m["max_abs_error_y_m"] <= 0.0025
        assert m["max_abs_wheel_speed_mps"] <= 1.0
        m = metrics(simulate(xy, 0.1, P, ctrl, initial_offset=(0.05, -0.05, 0.1)), with_offset=True)
        assert m["max_position_error_after_5s_m"] <= 0.0012


# The shipped model on the paper's Eqs. 14 to 18 (never seen in training), as the tracking table of
# docs/benchmarks/tracking.md.
# Bounds are about 3x what the shipped (domain-randomised) model measures (measured maxima over the five: clean
# 0.015 cm and 0.0014 rad, 0.207 cm 5 s after the offset, 0.361 cm with 5 % wheel noise); they depend on the model.
@pytest.mark.parametrize("eq", list(EQUATIONS))
def test_shipped_model_on_the_papers_references_clean_offset_and_noise(eq):
    ctrl = MernnController(load_model(None, P, 0.1))
    xy = reference(eq)
    clean = metrics(simulate(xy, 0.1, P, ctrl))
    assert max(clean["max_abs_error_x_m"], clean["max_abs_error_y_m"]) <= 0.0005
    assert clean["max_abs_error_yaw_rad"] <= 0.005
    offset = metrics(simulate(xy, 0.1, P, ctrl, initial_offset=(0.1, -0.1, 0.2)), with_offset=True)
    assert offset["max_position_error_after_5s_m"] <= 0.006
    noisy = metrics(simulate(xy, 0.1, P, ctrl, wheel_noise=0.05, seed=1))
    assert max(noisy["max_abs_error_x_m"], noisy["max_abs_error_y_m"]) <= 0.01
    assert max(m["max_abs_wheel_speed_mps"] for m in (clean, offset, noisy)) <= P.max_wheel_speed
    # The offset case needs feedback: open-loop feedforward is still more than 50 cm off after 5 s (65 to 127).
    drift = metrics(simulate(xy, 0.1, P, FeedforwardController(P), initial_offset=(0.1, -0.1, 0.2)),
                    with_offset=True)
    assert drift["max_position_error_after_5s_m"] > 0.5


def test_shipped_model_was_trained_with_the_committed_training_config():
    # The model file records the digest of the settings that trained it; it must be config/training.yaml's
    # (a model retrained with other settings, or a config edited without retraining, fails here).
    settings = load_settings(CONFIG / "training.yaml")
    model = load_model(None, P, 0.1)
    digest = settings_digest(settings)
    assert model.training["settings_sha256_16"] == digest
    assert model.training["seed"] == settings.seed
    assert model.layout == settings.network.layout and model.weights.UH.shape[0] == settings.network.hidden
    report = json.loads(default_model_path().with_name("mernn_default_report.json").read_text())
    assert report["summary"]["settings_sha256_16"] == digest
    assert report["settings"] == settings_document(settings)
    # The digest does see a change of any one setting.
    other = parse_settings({**yaml.safe_load((CONFIG / "training.yaml").read_text()), "seed": settings.seed + 1})
    assert settings_digest(other) != digest


def test_clean_trained_model_was_trained_with_the_committed_config_without_randomisation():
    # mernn_clean.json: `train --config config/training.yaml --no-randomisation` (randomisation.fraction = 0).
    import dataclasses

    settings = load_settings(CONFIG / "training.yaml")
    clean = dataclasses.replace(settings, randomisation=dataclasses.replace(settings.randomisation, fraction=0.0))
    model = load_model(default_model_path().with_name("mernn_clean.json"), P, 0.1)
    assert model.training["settings_sha256_16"] == settings_digest(clean) != settings_digest(settings)
