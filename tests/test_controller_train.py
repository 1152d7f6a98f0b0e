"""The training pipeline: deterministic for a seed, writes model + report + figures; config schema checks."""
from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from mrnav_controller.network.model_file import load_model
from mrnav_controller.training.train import main as train_main
from mrnav_controller.training.training_config import parse_settings
from mrnav_sim.model.kinematics import RobotParams
from figcheck import assert_plot
from conftest import CONFIG

TINY = {
    "seed": 3,
    "dataset": {"n_paths": 8, "steps": 20, "planner_maps": 2},  # the QOPSO-reference branch too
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
    # 8 random references plus the QOPSO windows of two random maps, split in halves; DAgger adds 4 paths.
    note = report["summary"]["planner_references"]
    windows = int(note.split()[0])
    assert note == f"{windows} QOPSO reference windows from 2 of 2 random maps" and windows >= 2
    learn, test = report["summary"]["learning_paths"], report["summary"]["testing_paths"]
    assert learn + test == 8 + windows + 4 and abs(learn - test) <= 1
    assert load_model(tmp_path / "b" / "m.json").training == load_model(tmp_path / "a" / "m.json").training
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
    for doc, message in (({"training": {"epochs": -1}}, "training.epochs must be an integer >= 1, got -1"),
                         ({"training": {"epochs": 0}}, "training.epochs must be an integer >= 1, got 0"),
                         ({"training": {"batch_size": 2.5}}, "training.batch_size must be an integer, got 2.5"),
                         ({"dagger": {"rounds": 1, "epochs": 0}}, "dagger.epochs must be an integer >= 1"),
                         # what once crashed the training with a traceback, some only after hours of it, or ran:
                         ({"dataset": {"n_paths": "abc"}}, "dataset.n_paths must be an integer, got 'abc'"),
                         ({"teacher": {"gain": "abc"}}, "teacher.gain must be a finite number"),
                         ({"training": {"lr": float("nan")}}, "training.lr must be a finite number, got nan"),
                         ({"training": {"lr": -1}}, r"training.lr must be > 0, got -1.0"),
                         ({"sample_time": 0}, r"sample_time must be > 0, got 0.0"),
                         ({"dataset": {"steps": 0}}, "dataset.steps must be an integer >= 2, got 0"),
                         ({"dataset": {"speed_min": 2, "speed_max": 1}}, "speed_max must be 0 <= low <= high"),
                         ({"network": {"alpha": 2}}, r"network.alpha must be in \(0, 1\), got 2.0"),
                         ({"evaluation": {"paths": 0}}, "evaluation.paths must be an integer >= 1, got 0"),
                         ({"evaluation": {"offset": [0.1]}}, "evaluation.offset must be a list of 3 finite numbers"),
                         ({"dataset": {"offset_fractions": [0.5, 0.1, 0.1]}}, "offset_fractions must be three"),
                         ({"randomisation": {"fraction": "abc"}}, "randomisation: a value of the wrong type"),
                         # a robot no scenario accepts (units slipped) trained a useless model with exit 0:
                         ({"robot": {"wheel_base": 20}}, r"robot.wheel_base: 20 m is more than 5 m .*centimetres"),
                         ({"robot": {"max_wheel_speed": 100}}, r"robot.max_wheel_speed: 100 m/s .*cm/s given"),
                         ({"robot": {"radius": 3.0}}, r"robot.radius: 3 m is more than 10 times the wheel_base")):
        with pytest.raises(ValueError, match=message):
            parse_settings(doc)
    parse_settings({"dagger": {"rounds": 0, "epochs": 0}})  # no rounds: their epochs are not used
    (tmp_path / "afile").write_text("")
    assert train_main(["--config", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "m.json")]) == 2
    capsys.readouterr()
    good = tmp_path / "good.yaml"
    good.write_text("training: {epochs: 1}\n")
    assert train_main(["--config", str(good), "--out", str(tmp_path / "afile" / "m.json")]) == 2
    assert "afile is a file, not a folder" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: [1\n")
    assert train_main(["--config", str(bad), "--out", str(tmp_path / "m.json")]) == 2
    assert "malformed YAML" in capsys.readouterr().err


def test_planner_references_count_and_name_the_maps_without_a_path(monkeypatch):
    # A map without a path is skipped, counted and named; any other exception is a bug and is not swallowed.
    import mrnav_planner.planner as planner_module
    from mrnav_controller.training.dataset import DatasetConfig, planner_references
    from mrnav_sim.model.kinematics import RobotParams

    real_plan = planner_module.plan
    cfg = DatasetConfig(steps=20, planner_maps=3, planner_seed_base=100)

    def fussy_plan(scenario, seed, *args, **kwargs):
        if seed == 101:
            raise planner_module.PlanningError("robot1", "no corridor (test)")
        return real_plan(scenario, seed, *args, **kwargs)

    monkeypatch.setattr(planner_module, "plan", fussy_plan)
    windows, note = planner_references(cfg, RobotParams(), 0.1, seed=0)
    assert windows.shape[1:] == (21, 2) and windows.shape[0] >= 2
    assert note.endswith("from 2 of 3 random maps; 1 failed (map seed 101: robot robot1: no corridor (test))")

    def broken_plan(scenario, seed, *args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(planner_module, "plan", broken_plan)
    with pytest.raises(ZeroDivisionError):
        planner_references(cfg, RobotParams(), 0.1, seed=0)


def test_train_refuses_before_training_what_it_could_not_write_or_run(tmp_path, capsys):
    """A negative seed, a model file not .json, a folder where the report or a figure goes: exit 2 before any
    work, and no output folder is left behind."""
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(TINY))
    for seed in ("-1",):
        assert train_main(["--config", str(good), "--out", str(tmp_path / "s" / "m.json"), "--seed", seed]) == 2
        assert "seed must be an integer >= 0, got -1" in capsys.readouterr().err
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        parse_settings({"seed": -3})
    assert train_main(["--config", str(good), "--out", str(tmp_path / "x" / "m.xyz")]) == 2
    assert "unknown file format '.xyz'; use one of .json" in capsys.readouterr().err
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "m_report.json").mkdir()
    assert train_main(["--config", str(good), "--out", str(tmp_path / "r" / "m.json")]) == 2
    assert "the report" in capsys.readouterr().err and not (tmp_path / "r" / "m.json").exists()
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "m_mse.png").mkdir()
    assert train_main(["--config", str(good), "--out", str(tmp_path / "f" / "m.json")]) == 2
    assert "a figure" in capsys.readouterr().err
    assert train_main(["--config", str(good), "--out", str(tmp_path / "f" / "m.json"), "--no-plots"]) == 0
    assert not (tmp_path / "s").exists() and not (tmp_path / "x").exists()


def test_the_quick_config_trains_a_model_that_drives(tmp_path):
    """config/training_quick.yaml (docs/tracking.md: the pipeline checked in seconds) trains a model the loader takes
    for the shipped robot and sample time, and its held-out closed-loop error is under a centimetre."""
    out = tmp_path / "quick.json"
    assert train_main(["--config", str(CONFIG / "training_quick.yaml"), "--out", str(out), "--no-plots"]) == 0
    model = load_model(out)
    model.check_robot(RobotParams(), 0.1, str(out))
    clean = json.loads((tmp_path / "quick_report.json").read_text())["held_out_tracking"]["clean"]
    assert max(clean["max_abs_error_x_m"], clean["max_abs_error_y_m"]) < 0.01, clean
