"""The training pipeline: deterministic for a seed, writes model + report + figures; config schema checks."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mrnav_controller.model_file import load_model
from mrnav_controller.train import main as train_main
from mrnav_controller.training_config import parse_settings
from figcheck import assert_plot

TINY = {
    "seed": 3,
    "dataset": {"n_paths": 8, "steps": 20, "planner_maps": 0},
    "network": {"hidden": 4},
    "training": {"epochs": 3, "batch_size": 4, "lbfgs_iterations": 2},
    "dagger": {"rounds": 1, "paths": 4, "epochs": 2},
    "evaluation": {"paths": 2},
}


def test_train_command_is_deterministic_and_writes_its_outputs(tmp_path):
    cfg = tmp_path / "training.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    assert train_main(["--config", str(cfg), "--out", str(tmp_path / "a" / "m.json")]) == 0
    assert train_main(["--config", str(cfg), "--out", str(tmp_path / "b" / "m.json"), "--no-plots"]) == 0
    a, b = load_model(tmp_path / "a" / "m.json"), load_model(tmp_path / "b" / "m.json")
    np.testing.assert_array_equal(a.weights.UH, b.weights.UH)
    np.testing.assert_array_equal(a.weights.VO, b.weights.VO)
    report = json.loads((tmp_path / "a" / "m_report.json").read_text())
    assert len(report["history"]) == 3 + 2 + 1  # Adam epochs, DAgger epochs, L-BFGS
    assert {"cost_learn", "cost_test", "mse_learn", "accuracy_learn"} <= set(report["history"][0])
    assert report["summary"]["learning_paths"] == 4 + 2 and report["summary"]["testing_paths"] == 4 + 2
    assert_plot(tmp_path / "a" / "m_mse.png")
    assert_plot(tmp_path / "a" / "m_accuracy.png")
    assert train_main(["--config", str(cfg), "--out", str(tmp_path / "c" / "m.json"), "--seed", "4",
                       "--no-plots"]) == 0
    assert not np.array_equal(load_model(tmp_path / "c" / "m.json").weights.UH, a.weights.UH)


def test_config_schema_refuses_unknown_keys_and_bad_values(tmp_path, capsys):
    with pytest.raises(ValueError, match="dataset: unknown key"):
        parse_settings({"dataset": {"n_path": 3}})
    with pytest.raises(ValueError, match="network.layout must be one of"):
        parse_settings({"network": {"layout": "fancy"}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: [1\n")
    assert train_main(["--config", str(bad), "--out", str(tmp_path / "m.json")]) == 2
    assert "malformed YAML" in capsys.readouterr().err
