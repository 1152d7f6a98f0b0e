"""The YAML reader of user-written files (mrnav_sim.model.yaml_file): keys given twice, YAML 1.2 numbers, nesting;
and every user file's loader uses it (scenario and map: tests/test_scenario.py, tests/test_occupancy_map.py)."""
from __future__ import annotations

import time

import pytest
import yaml

from mrnav_sim.model.yaml_file import MAX_DEPTH, YamlFileError, dump_yaml, load_yaml, number_message

from conftest import CONFIG


def refusal(text: str) -> str:
    with pytest.raises(yaml.YAMLError) as err:
        load_yaml(text)
    return err.value.problem


def test_a_key_given_twice_is_named_with_its_place_and_both_lines():
    assert refusal("a: 1\nb:\n  c: 2\n  c: 3\n") == "b: key 'c' given twice (lines 3 and 4)"
    assert refusal("r:\n  - {name: x, start: [1, 2], start: [3, 4]}\n") == \
        "r[0]: key 'start' given twice (line 2, columns 15 and 30)"
    assert refusal("a: 1\nb: 2\na: 3\n") == "key 'a' given twice (lines 1 and 3)"
    assert refusal("1: a\n1.0: b\n") == "key 1.0 given twice (lines 1 and 2)"  # one Python key
    assert load_yaml("1: a\n'1': b\n") == {1: "a", "1": "b"}  # two
    # a merge key's values may be overridden (that is what it is for), and the same anchor may be used twice
    assert load_yaml("x: &a {k: 1, j: 2}\ny: {<<: *a, k: 3}\nz: *a\n") == \
        {"x": {"k": 1, "j": 2}, "y": {"k": 3, "j": 2}, "z": {"k": 1, "j": 2}}


def test_numbers_are_yaml_1_2():
    doc = load_yaml("a: 1e-6\nb: 5e0\nc: 1.0e9\nd: 010\ne: 5:00\nf: 0o10\ng: 0x1F\nh: .inf\ni: -.5\nj: +3\n"
                    "k: 1_000\nl: 2.\nm: yes\nn: 'x'\n")
    assert doc == {"a": 1e-6, "b": 5.0, "c": 1e9, "d": 10, "e": "5:00", "f": 8, "g": 31, "h": float("inf"),
                   "i": -0.5, "j": 3, "k": "1_000", "l": 2.0, "m": True, "n": "x"}
    assert isinstance(doc["b"], float) and isinstance(doc["d"], int)


def test_the_files_of_the_repository_read_as_before():
    for path in sorted(CONFIG.rglob("*.yaml")):
        text = path.read_text()
        assert load_yaml(text) == yaml.safe_load(text), path


def test_what_dump_yaml_writes_reads_back_the_same():
    doc = {"name": "1e5", "b": "010", "c": "5:00", "d": 1e-6, "e": "yes", "f": 10, "g": [0.5, "0x1"]}
    text = dump_yaml(doc, sort_keys=False)
    assert load_yaml(text) == doc and yaml.safe_load(text) == doc


def test_nesting_too_deep_is_refused_in_words_and_anchors_cost_nothing():
    deep = "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1)
    assert refusal(deep) == f"nested too deeply (more than {MAX_DEPTH} levels of mappings and lists)"
    assert refusal("a: " + "{a: " * 100_000 + "}" * 100_000).startswith("nested too deeply")
    assert load_yaml("[" * MAX_DEPTH + "]" * MAX_DEPTH) is not None
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
    started = time.perf_counter()
    assert len(load_yaml(bomb)) == 9
    assert time.perf_counter() - started < 5.0


def test_the_c_parser_reads_the_same_documents_and_keeps_the_rules():
    """load_yaml reads with libyaml's C parser (FastLoader, five times faster on a task list of 10 000 tasks) and
    falls back to PyYAML's own parser: the same documents, the same types, the same refusals and messages."""
    from mrnav_sim.model.yaml_file import FastLoader, StrictLoader, _read

    assert FastLoader is not None, "PyYAML's wheels carry libyaml"
    texts = ["a: 1e-6\nb: 5e0\nc: 1.0e9\nd: 010\ne: 5:00\nf: 0o10\ng: 0x1F\nh: .inf\ni: -.5\nj: +3\n"
             "k: 1_000\nl: 2.\nm: yes\nn: 'x'\no: ~\np: 2026-12-17\nq: !!str 5\n",
             "x: &a {k: 1, j: 2}\ny: {<<: *a, k: 3}\nz: *a\n", "1: a\n'1': b\n", "",
             *(path.read_text() for path in sorted(CONFIG.rglob("*.yaml")))]
    for text in texts:
        fast, strict = _read(FastLoader(text)), _read(StrictLoader(text))
        assert fast == strict and repr(fast) == repr(strict), text[:80]  # (repr: 1 and 1.0, True and 1 differ)
    for text in ("a: 1\nb:\n  c: 2\n  c: 3\n", "[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1)):
        with pytest.raises(YamlFileError) as fast:
            _read(FastLoader(text))  # the duplicate walk applies the nesting limit the C composer does not
        with pytest.raises(YamlFileError) as strict:
            _read(StrictLoader(text))
        assert fast.value.problem == strict.value.problem
    import mrnav_sim.model.yaml_file as yaml_file

    class NotRead(yaml_file.StrictLoader):
        def __init__(self, stream):
            raise AssertionError("read a second time by PyYAML's parser")

    original, yaml_file.StrictLoader = yaml_file.StrictLoader, NotRead
    try:  # a key given twice is our own message: not read again (a big task list took four times as long)
        assert refusal("a: 1\nb:\n  c: 2\n  c: 3\n") == "b: key 'c' given twice (lines 3 and 4)"
    finally:
        yaml_file.StrictLoader = original
    for bad in ("a: b: c\n", "a: [1, 2\n", "a:\n\t- 1\n"):  # libyaml's words differ: PyYAML's message is given
        with pytest.raises(yaml.YAMLError) as strict:
            _read(StrictLoader(bad))
        with pytest.raises(yaml.YAMLError) as got:
            load_yaml(bad)
        assert str(got.value) == str(strict.value)


def test_a_number_written_as_text_is_said_so():
    assert number_message("1e-6") == "'1e-6' is read as text, not a number: write it as 1.0e-6, unquoted"
    assert number_message("30") == "'30' is read as text, not a number: write it as 30, unquoted"
    assert number_message(" 2.5e10") == "' 2.5e10' is read as text, not a number: write it as 2.5e+10, unquoted"
    assert number_message(".5E3") == "'.5E3' is read as text, not a number: write it as .5e+3, unquoted"
    assert number_message("1_000.5") == "'1_000.5' is read as text, not a number: write it as 1000.5, unquoted"
    assert number_message("inf") == "must be a finite number, got 'inf'"
    assert number_message("fast") == "must be a finite number, got 'fast'"
    assert number_message(True, "a number") == "must be a number, got True"


def test_the_disturbance_profile_reader_is_strict(tmp_path):
    from mrnav_sim.sim.disturbances import load_disturbances

    path = tmp_path / "d.yaml"
    path.write_text("disturbances:\n  wheel_noise: 0.05\n  wheel_noise: 0.5\n")
    with pytest.raises(ValueError) as err:
        load_disturbances(str(path))
    assert str(err.value) == f"invalid disturbances file {path}: malformed YAML: disturbances: key 'wheel_noise' " \
                             f"given twice (lines 2 and 3)"
    path.write_text("disturbances:\n  wheel_noise: '0.05'\n")
    with pytest.raises(ValueError) as err:
        load_disturbances(str(path))
    assert str(err.value) == f"invalid disturbances file {path}:\n  - disturbances.wheel_noise: '0.05' is read as " \
                             f"text, not a number: write it as 0.05, unquoted"
    path.write_text("disturbances:\n  wheel_noise: 5e-2\n")
    assert load_disturbances(str(path)).wheel_noise == 0.05


def test_the_task_list_reader_is_strict(tmp_path):
    from mrnav_sim.launch.task_list import TaskListError, load_tasks
    from mrnav_sim.model.scenario import load_scenario

    scenario = load_scenario(CONFIG / "paper_three_robots.yaml")
    path = tmp_path / "t.yaml"
    path.write_text("- {robot: robot1, goal: [3.0, 2.0], goal: [6.0, 1.0]}\n")
    with pytest.raises(TaskListError) as err:
        load_tasks(path, scenario)
    assert str(err.value) == f"task list {path}: cannot be read: [0]: key 'goal' given twice (line 1, columns 19 " \
                             f"and 37)"
    path.write_text("- {robot: robot1, goal: [3.0, 2.0], at: '2.5'}\n")
    with pytest.raises(TaskListError) as err:
        load_tasks(path, scenario)
    assert str(err.value) == f"task list {path}: task 0: at must be a number of simulated seconds >= 0, got '2.5' " \
                             f"('2.5' is read as text, not a number: write it as 2.5, unquoted)"
    path.write_text("- {robot: robot1, goal: [3.0, 2.0], at: 25e-1}\n")
    assert load_tasks(path, scenario)[0].at == 2.5


def test_the_training_config_reader_is_strict(tmp_path):
    from mrnav_controller.training.training_config import load_settings

    path = tmp_path / "training.yaml"
    path.write_text("seed: 1\nseed: 2\n")
    with pytest.raises(ValueError) as err:
        load_settings(path)
    assert str(err.value) == f"malformed YAML in {path}: key 'seed' given twice (lines 1 and 2)"
    path.write_text("sample_time: '1e-1'\ntraining: {epochs: '80'}\n")
    with pytest.raises(ValueError) as err:
        load_settings(path)
    assert str(err.value) == (f"invalid training config {path}:\n"
                              f"  - sample_time: '1e-1' is read as text, not a number: write it as 1.0e-1, unquoted\n"
                              f"  - training.epochs: '80' is read as text, not a number: write it as 80, unquoted")
    path.write_text("sample_time: 1e-1\n")
    assert load_settings(path).sample_time == 0.1


def test_the_errors_are_yaml_errors():
    assert issubclass(YamlFileError, yaml.YAMLError)
