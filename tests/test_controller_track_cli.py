"""The track command's contract: JSON fields, exit codes and messages for bad CSV files."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from mrnav_controller.evaluation.reference_csv import write_reference
from mrnav_controller.evaluation.track import main as track_main
from figcheck import assert_plot

FIELDS = {"steps", "max_abs_error_x_m", "max_abs_error_y_m", "max_abs_error_yaw_rad", "rms_error_position_m",
          "final_position_error_m", "max_abs_wheel_speed_mps", "saturated_steps"}


@pytest.fixture
def ref_csv(tmp_path):
    k = np.arange(101)
    xy = np.column_stack([0.02 * k, 0.3 * np.sin(0.02 * k)])
    path = tmp_path / "ref.csv"
    write_reference(path, xy, 0.1)
    return path


@pytest.mark.parametrize("controller", ["mernn", "kanayama", "feedforward"])
def test_json_fields(tmp_path, ref_csv, controller):
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(ref_csv), "--out", str(out), "--controller", controller]) == 0
    result = json.loads(out.read_text())
    assert set(result) == FIELDS
    assert result["steps"] == 100
    assert result["max_abs_error_x_m"] < 0.01 and result["saturated_steps"] == 0


def test_offset_adds_the_settling_field_and_noise_is_seeded(tmp_path, ref_csv):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = ["--reference", str(ref_csv), "--initial-offset", "0.1", "-0.1", "0.2", "--wheel-noise", "0.05",
            "--seed", "4"]
    assert track_main(args + ["--out", str(a)]) == 0
    assert track_main(args + ["--out", str(b)]) == 0
    ra, rb = json.loads(a.read_text()), json.loads(b.read_text())
    assert set(ra) == FIELDS | {"max_position_error_after_5s_m"}
    assert ra == rb
    assert ra["max_abs_error_x_m"] >= 0.1 - 1e-9  # the offset itself is an error at sample 0


def test_plot_is_written(tmp_path, ref_csv):
    fig = tmp_path / "fig.png"
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "r.json"), "--plot", str(fig)]) == 0
    assert_plot(fig)


@pytest.mark.parametrize("content, message", [
    (None, "not found"),
    ("", "empty"),
    ("time,x,y\n0,0,0\n0.1,1,0\n", "header must be 't,x,y'"),
    ("t,x,y\n0,0,0\n0.1,abc,0\n", "line 3: not a number"),
    ("t,x,y\n0,0,0\n0.1,nan,0\n", "NaN or infinite"),
    ("t,x,y\n0,0,0\n", "at least 2 samples"),
    ("t,x,y\n0,0,0\n0.1,0.01,0\n0.3,0.02,0\n", "not uniformly sampled"),
    ("t,x,y\n0,0,0\n0.1,0.01\n", "expected 3 values"),
])
def test_bad_csv_exits_non_zero_with_a_clear_message(tmp_path, python_exe, content, message):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    proc = subprocess.run([python_exe, "-m", "mrnav_controller.track", "--reference", str(path), "--out",
                           str(tmp_path / "r.json")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "r.json").exists()


def test_unusable_model_exits_3(tmp_path, ref_csv, capsys):
    bad = tmp_path / "m.json"
    bad.write_text("[]")
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "r.json"), "--model", str(bad)]) == 3
    assert "top level must be a JSON object" in capsys.readouterr().err


def test_a_model_of_another_robot_is_refused_with_where_it_runs(tmp_path, ref_csv, capsys):
    """track drives the paper's robot; a model trained for a wheel base of 0.3 m was refused with no way on."""
    import json

    from mrnav_controller.network.model_file import default_model_path

    doc = json.loads(default_model_path().read_text())
    doc["robot"]["wheel_base"] = 0.3
    other = tmp_path / "wb3.json"
    other.write_text(json.dumps(doc))
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "r.json"), "--model", str(other)]) == 3
    err = capsys.readouterr().err
    assert "trained for wheel_base = 0.3 but the robot has 0.2" in err and "runs with --robot FILE" in err
    # the robot of a scenario or training config of its own: driven with that robot
    robot = tmp_path / "robot.yaml"
    robot.write_text("robot: {wheel_base: 0.3}\n")
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "r.json"), "--model", str(other),
                       "--robot", str(robot)]) == 0
    assert json.loads((tmp_path / "r.json").read_text())["steps"] == 100
    # and the shipped model is refused on that robot, naming the file
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "s.json"), "--robot", str(robot)]) == 3
    assert f"track drives the robot of {robot}: wheel base 0.3 m" in capsys.readouterr().err


@pytest.mark.parametrize("text,message", [
    ("robot: {wheel_base: 20}\n", "robot.wheel_base: 20 m is more than 5 m"),
    ("robot: {wheel_bas: 0.3}\n", "unknown key 'wheel_bas'"),
    ("robot: {max_wheel_speed: -1}\n", "robot.max_wheel_speed: must be > 0"),
    ("name: x\n", "no 'robot:' mapping"),
])
def test_a_bad_robot_file_is_refused_before_any_work(tmp_path, ref_csv, capsys, text, message):
    robot = tmp_path / "robot.yaml"
    robot.write_text(text)
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(ref_csv), "--out", str(out), "--robot", str(robot)]) == 2
    assert message in capsys.readouterr().err and not out.exists()


def test_unusable_output_paths_exit_2_before_any_work_and_create_nothing(tmp_path, ref_csv, capsys):
    # the same checks as the plan command's: a figure format it cannot write, a file in the way (a missing
    # folder it creates, as train does)
    out = tmp_path / "o.json"
    assert track_main(["--reference", str(ref_csv), "--out", str(out), "--plot", str(tmp_path / "p.txt")]) == 2
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "o.png")]) == 2  # JSON in a .png
    assert not (tmp_path / "o.png").exists()
    assert "unknown figure format '.txt'" in capsys.readouterr().err and not out.exists()
    (tmp_path / "afile").write_text("")
    assert track_main(["--reference", str(ref_csv), "--out", str(tmp_path / "afile" / "o.json")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_a_reference_at_another_sample_time_is_named_as_the_references(tmp_path, capsys):
    k = np.arange(201)
    path = tmp_path / "ref05.csv"
    write_reference(path, np.column_stack([0.01 * k, np.zeros_like(k, dtype=float)]), 0.05)
    assert track_main(["--reference", str(path), "--out", str(tmp_path / "r.json")]) == 3
    err = capsys.readouterr().err
    assert f"{path} is sampled every 0.05 s" in err and "trained for sample_time = 0.1 s" in err, err
    assert track_main(["--reference", str(path), "--out", str(tmp_path / "r.json"), "--controller", "kanayama"]) == 0


def test_an_output_that_is_an_input_is_refused(tmp_path, ref_csv, capsys):
    before = ref_csv.read_text()
    assert track_main(["--reference", str(ref_csv), "--out", str(ref_csv)]) == 2
    assert "is the --reference file: it would be overwritten" in capsys.readouterr().err
    assert ref_csv.read_text() == before


def test_the_result_is_strict_json_also_for_a_reference_shorter_than_5_s(tmp_path):
    k = np.arange(3)
    path = tmp_path / "short.csv"
    write_reference(path, np.column_stack([0.02 * k, np.zeros(3)]), 0.1)
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(path), "--out", str(out), "--initial-offset", "0.01", "0", "0"]) == 0
    result = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))
    assert result["max_position_error_after_5s_m"] is None


def test_unit_slips_are_refused_with_a_hint(tmp_path, ref_csv, capsys):
    """Percent for a fraction, degrees for radians, milliseconds for seconds: exit 2 and the hint, nothing written."""
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(ref_csv), "--out", str(out), "--wheel-noise", "5"]) == 2
    assert "percent given for a fraction? 5 % is 0.05" in capsys.readouterr().err
    assert track_main(["--reference", str(ref_csv), "--out", str(out), "--initial-offset", "0", "0", "30"]) == 2
    assert "beyond a full turn (degrees given for radians?)" in capsys.readouterr().err
    lines = ref_csv.read_text().splitlines()
    ms = tmp_path / "ms.csv"
    ms.write_text("\n".join([lines[0]] + [",".join([f"{1000 * float(ln.split(',')[0]):g}", *ln.split(",")[1:]])
                                          for ln in lines[1:]]) + "\n")
    assert track_main(["--reference", str(ms), "--out", str(out), "--controller", "kanayama"]) == 2
    assert "milliseconds given for seconds?" in capsys.readouterr().err
    deg = tmp_path / "deg.csv"
    deg.write_text("t,x,y,yaw\n" + "".join(f"{0.1 * k:.1f},{0.01 * k:.3f},0.0,{90.0 if k > 5 else 0.0}\n"
                                           for k in range(12)))
    assert track_main(["--reference", str(deg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 8: yaw 90 rad is beyond a full turn" in err and "degrees given for radians?" in err, err
    # a heading in degrees from the first line, turning slowly, with one leap later: the first line beyond a turn
    deg.write_text("t,x,y,yaw\n" + "".join(f"{0.1 * k:.1f},{0.01 * k:.3f},0.0,{-46.5 - k - (120 if k > 9 else 0)}\n"
                                           for k in range(12)))
    assert track_main(["--reference", str(deg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 2: yaw -46.5 rad is beyond a full turn" in err, err
    assert not out.exists()
