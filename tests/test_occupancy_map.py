"""Occupancy-grid maps (map_server YAML + PGM) as scenario obstacles: reading, thresholds, rectangles, the scenario's
``map`` key, its messages, the written-out copy, planning through the shipped lab map, and the ``/map`` message."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mrnav_sim.model.geometry import min_signed_distance
from mrnav_sim.model.occupancy_map import MapError, cell_rectangles, load_map, read_pgm
from mrnav_sim.model.scenario import ScenarioError, load_scenario, parse_scenario, self_contained

from conftest import REPO

LAB = REPO / "config" / "lab_map.yaml"


def write_pgm(path: Path, img: np.ndarray, plain: bool = False, maxval: int = 255, comment: bool = True) -> None:
    h, w = img.shape
    head = b"P2\n" if plain else b"P5\n"
    head += b"# a comment\n" if comment else b""
    head += b"%d %d\n%d\n" % (w, h, maxval)
    if plain:
        body = "\n".join(" ".join(str(int(v)) for v in row) for row in img).encode()
    else:
        body = img.astype(">u2" if maxval > 255 else "u1").tobytes()
    path.write_bytes(head + body)


def write_map(folder: Path, img: np.ndarray, **keys) -> Path:
    write_pgm(folder / "m.pgm", img)
    doc = {"image": "m.pgm", "resolution": 0.1, "origin": [1.0, -2.0, 0.0], "negate": 0,
           "occupied_thresh": 0.65, "free_thresh": 0.196, **keys}
    (folder / "m.yaml").write_text(yaml.safe_dump(doc))
    return folder / "m.yaml"


@pytest.mark.parametrize("seed", range(20))
def test_rectangles_cover_exactly_the_blocked_cells_once(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((int(rng.integers(1, 30)), int(rng.integers(1, 30)))) < rng.uniform(0.1, 0.9)
    if seed % 4 == 0:  # blocks and walls, as maps have them, not only noise
        mask[2:9, 3:12] = True
    cover = np.zeros(mask.shape, dtype=int)
    for r0, r1, c0, c1 in cell_rectangles(mask):
        assert r0 < r1 and c0 < c1
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, mask.astype(int))  # every blocked cell once, no free cell


def test_rectangles_merge_a_wall_into_one():
    mask = np.zeros((50, 40), dtype=bool)
    mask[:, 10:12] = True
    assert cell_rectangles(mask) == [(0, 50, 10, 12)]


@pytest.mark.parametrize("plain,maxval", [(False, 255), (True, 255), (False, 65535)])
def test_pgm_binary_plain_and_16_bit(tmp_path, plain, maxval):
    img = np.arange(12).reshape(3, 4) * (maxval // 11)
    write_pgm(tmp_path / "a.pgm", img, plain=plain, maxval=maxval)
    pixels, got_max = read_pgm(tmp_path / "a.pgm")
    assert got_max == maxval and np.array_equal(pixels, img)


def test_pgm_refuses_png_and_short_data(tmp_path):
    (tmp_path / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 30)
    with pytest.raises(ValueError, match="PNG image: only PGM images"):
        read_pgm(tmp_path / "a.png")
    (tmp_path / "b.pgm").write_bytes(b"P5\n4 4\n255\n" + b"\0" * 5)
    with pytest.raises(ValueError, match="cut short"):
        read_pgm(tmp_path / "b.pgm")


def test_thresholds_as_map_server_reads_them(tmp_path):
    # white free, black occupied, map_saver's grey 205 unknown (50/255 = 0.196 is not below free_thresh 0.196)
    img = np.array([[254, 0, 205], [255, 50, 100]])
    grid = load_map(write_map(tmp_path, img))
    # bottom row first: the image's last row is row 0; 100 is 155/255 = 0.61 occupied, not above 0.65: unknown
    assert grid.values.tolist() == [[0, 100, -1], [0, 100, -1]]
    assert grid.bounds == pytest.approx((1.0, -2.0, 1.3, -1.8))
    negated = load_map(write_map(tmp_path, img, negate=1))
    assert negated.values.tolist() == [[100, -1, -1], [100, 0, 100]]


def test_map_rectangles_in_metres(tmp_path):
    img = np.full((4, 5), 254)
    img[0, 1:3] = 0  # the top row: y from -2 + 3 * 0.1 to -2 + 4 * 0.1
    img[3, 4] = 205
    rects = load_map(write_map(tmp_path, img)).rectangles()
    assert sorted(rects) == sorted([((1.1, -1.7), (1.3, -1.6)), ((1.4, -2.0), (1.5, -1.9))])


def test_bad_map_files_are_refused_with_every_problem(tmp_path):
    path = write_map(tmp_path, np.full((3, 3), 254), origin=[0, 0, 0.5], resolution=-1, frame="map",
                     free_thresh=0.9)
    with pytest.raises(MapError) as err:
        load_map(path)
    text = str(err.value)
    for said in ("frame: unknown key", "resolution: must be > 0 m", "only maps with yaw 0",
                 "0 <= free_thresh <= occupied_thresh <= 1"):
        assert said in text, text
    (tmp_path / "n.yaml").write_text("image: none.pgm\nresolution: 0.05\n")
    with pytest.raises(MapError, match=r"origin: required.*none.pgm: file not found"):
        load_map(tmp_path / "n.yaml")


def _cell_centres_inside(scn, grid):
    """(H, W) bool: which of the grid's cell centres lie inside the scenario's obstacles."""
    j, c = np.mgrid[0:grid.values.shape[0], 0:grid.values.shape[1]]
    x0, y0 = grid.origin
    centres = np.column_stack([x0 + (c.ravel() + 0.5) * grid.resolution, y0 + (j.ravel() + 0.5) * grid.resolution])
    return (min_signed_distance(list(scn.obstacles), centres) < 0).reshape(grid.values.shape)


def test_scenario_map_gives_workspace_and_obstacles_after_the_files_own(tmp_path):
    scn = load_scenario(LAB)
    grid = load_map(REPO / "config" / "maps" / "lab.yaml")
    assert scn.workspace.bounds == pytest.approx(grid.bounds)
    assert grid.bounds == pytest.approx((0.0, 0.0, 6.0, 4.0))
    assert scn.map_from == 0 and len(scn.obstacles) == len(grid.rectangles(0.1))
    assert scn.map_file == str((REPO / "config" / "maps" / "lab.yaml").resolve())
    assert (grid.values == -1).sum() == 36  # the grey patch counts (unknown is blocked)
    # in blocks of 10 cm (the default map_block): every blocked cell inside, and nothing more than its 2 x 2 block
    inside = _cell_centres_inside(scn, grid)
    assert np.all(inside[grid.blocked])
    blocks = grid.blocked.reshape(40, 2, 60, 2).any(axis=(1, 3)).repeat(2, axis=0).repeat(2, axis=1)
    assert np.array_equal(inside, blocks) and inside.sum() > grid.blocked.sum()
    # map_block 0: each cell as it is, exactly
    doc = yaml.safe_load(LAB.read_text())
    doc.update(map=str(REPO / "config" / "maps" / "lab.yaml"), map_block=0)
    exact = parse_scenario(doc, str(tmp_path / "s.yaml"))
    assert np.array_equal(_cell_centres_inside(exact, grid), grid.blocked)
    doc.update(map_block=0.15)  # 3 cells a block: still covering every blocked cell
    coarse = parse_scenario(doc, str(tmp_path / "s.yaml"))
    assert np.all(_cell_centres_inside(coarse, grid)[grid.blocked])
    assert all(ob.hi[0] <= 6.0 and ob.hi[1] <= 4.0 for ob in coarse.obstacles)  # not beyond the map's edge


def test_blocks_cut_a_noisy_map_to_few_rectangles(tmp_path):
    rng = np.random.default_rng(5)
    img = np.full((200, 300), 254)
    img[:, 146:154][rng.random((200, 8)) < 0.7] = 0  # a wall as a scan maps it: a band of ragged cells
    grid = load_map(write_map(tmp_path, img))
    fine, blocked = grid.rectangles(), grid.rectangles(0.4)
    assert len(blocked) < len(fine) / 2, (len(blocked), len(fine))
    assert grid.block_cells(0.4) == 4 and grid.block_cells(0.05) == 1 and grid.block_cells(0.39) == 3


def test_scenario_map_messages_name_the_map_and_its_cells(tmp_path):
    doc = yaml.safe_load(LAB.read_text())
    doc["map"] = str(REPO / "config" / "maps" / "lab.yaml")
    doc["obstacles"] = [{"type": "circle", "center": [4.5, 3.0], "radius": 0.2}]
    doc["robots"][0]["start"] = [1.5, 3.2]  # on the table
    doc["robots"][1]["goal"] = [2.15, 0.35]  # in the unknown patch
    doc["robots"][2]["goal"] = [4.5, 3.1]  # in the file's own circle
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc, str(tmp_path / "s.yaml"))
    text = str(err.value)
    assert "start [1.5, 3.2] is inside the map's blocked cells (occupied or unknown) at x 1.00..2.20, y 2.90..3.50 m " \
           "(an occupied cell)" in text, text
    assert "goal [2.15, 0.35] is inside the map's blocked cells (occupied or unknown) at x 2.00..2.30, y 0.20..0.50 m " \
           "(an unknown cell)" in text, text
    assert "goal [4.5, 3.1] is inside obstacles[0] (a circle)" in text, text
    doc = yaml.safe_load(LAB.read_text())
    doc["map"] = "nowhere.yaml"
    with pytest.raises(ScenarioError, match=r"map \(.*nowhere.yaml\): cannot be read"):
        parse_scenario(doc, str(tmp_path / "s.yaml"))  # relative to the scenario's folder
    del doc["map"]
    with pytest.raises(ScenarioError, match="workspace"):
        parse_scenario(doc, str(tmp_path / "s.yaml"))  # without a map, the workspace is required again


def test_written_out_scenario_reads_the_same_without_the_map(tmp_path):
    scn = load_scenario(LAB)
    doc = self_contained(scn)
    assert "map" not in doc and "map" in scn.raw  # the document read is not changed
    (tmp_path / "copy.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    again = load_scenario(tmp_path / "copy.yaml")  # no map files beside it
    assert again.map_file is None and again.workspace == scn.workspace
    assert again.obstacles == scn.obstacles and again.robots == scn.robots


def test_planned_paths_keep_clear_of_the_map():
    from mrnav_planner.planner import plan

    scn = load_scenario(LAB)
    result = plan(scn)
    margin = scn.safety_radius
    for r in result.robots:
        xy = np.column_stack([r.reference.x, r.reference.y])
        assert min_signed_distance(list(scn.obstacles), xy).min() >= margin - 1e-6, r.name
        task = scn.task(r.name)
        assert math.dist(xy[-1], task.goal) < 1e-9
    # the robots swapping rooms go through the door (x 3.0..3.1, y 1.7..2.5 m)
    for name in ("robot1", "robot2", "robot3"):
        r = next(r for r in result.robots if r.name == name)
        at_wall = np.abs(np.asarray(r.reference.x) - 3.05) < 0.05
        assert at_wall.any() and np.all((np.asarray(r.reference.y)[at_wall] > 1.7 + margin - 1e-6)
                                        & (np.asarray(r.reference.y)[at_wall] < 2.5 - margin + 1e-6)), name


def test_occupancy_grid_message_matches_the_map():
    from mrnav_planner.planner_node import occupancy_grid

    scn = load_scenario(LAB)
    msg = occupancy_grid(scn)
    assert msg.header.frame_id == "map" and msg.info.resolution == pytest.approx(0.05)
    assert (msg.info.width, msg.info.height) == (120, 80)
    assert (msg.info.origin.position.x, msg.info.origin.position.y, msg.info.origin.orientation.w) == (0.0, 0.0, 1.0)
    data = np.asarray(msg.data).reshape(80, 120)
    assert np.array_equal(data, scn.occupancy.values)
    assert data[0, 0] == 100 and data[40, 30] == 0 and data[5, 42] == -1  # wall, free, the unknown patch
    assert occupancy_grid(load_scenario(REPO / "config" / "paper_three_robots.yaml")) is None


def test_a_run_folder_copy_carries_its_map(tmp_path):
    import shutil

    from mrnav_sim.model.scenario import with_map_in

    src = tmp_path / "src"
    shutil.copytree(REPO / "config" / "maps", src / "maps")
    shutil.copy(LAB, src / "lab_map.yaml")
    scn = load_scenario(src / "lab_map.yaml")
    run = tmp_path / "run"
    doc = with_map_in(scn, run)
    (run / "scenario.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    shutil.rmtree(src)
    again = load_scenario(run / "scenario.yaml")
    assert doc["map"] == "map.yaml" and sorted(p.name for p in run.iterdir()) == ["map.pgm", "map.yaml",
                                                                                  "scenario.yaml"]
    assert again.obstacles == scn.obstacles and again.workspace == scn.workspace
    assert np.array_equal(again.occupancy.values, scn.occupancy.values)
    # without a map: the document as read
    plain = load_scenario(REPO / "config" / "paper_three_robots.yaml")
    assert with_map_in(plain, tmp_path / "other") == plain.raw and not (tmp_path / "other").exists()


def test_map_savers_unknown_grey_stays_unknown_at_nav2s_free_thresh(tmp_path):
    # Nav2's map_saver_cli writes free_thresh 0.25; its unknown grey 205 (occupancy 0.196) is below it, and
    # map_server reads it as free: here it stays unknown (blocked)
    img = np.array([[254, 205, 0]])
    assert load_map(write_map(tmp_path, img, free_thresh=0.25)).values.tolist() == [[0, -1, 100]]
    assert load_map(write_map(tmp_path, np.array([[254, 210, 0]]), free_thresh=0.25)).values.tolist() == [[0, 0, 100]]


def test_unit_slips_of_a_map_are_named(tmp_path):
    path = write_map(tmp_path, np.full((4, 4), 254), resolution=5)
    with pytest.raises(MapError, match=r"resolution: 5 m per cell is more than 1 m .*centimetres given for metres\?"):
        load_map(path)
    doc = yaml.safe_load(LAB.read_text())
    doc.update(map=str(REPO / "config" / "maps" / "lab.yaml"), map_block=10)
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc, str(tmp_path / "s.yaml"))
    assert err.value.problems == ["map_block: 10 m is more than 1 m (blocks of the map's cells, in metres, usually "
                                  "0.1: centimetres given for metres?)"], err.value.problems


def test_a_workspace_beyond_the_map_is_unknown_there(tmp_path):
    doc = yaml.safe_load(LAB.read_text())
    doc["map"] = str(REPO / "config" / "maps" / "lab.yaml")
    doc["workspace"] = {"xmin": -2.0, "ymin": -1.0, "xmax": 8.0, "ymax": 4.0}
    scn = parse_scenario(doc, str(tmp_path / "s.yaml"))
    # every point of the workspace outside the map's 6 m x 4 m is inside an obstacle
    outside = np.array([[-1.0, 2.0], [7.0, 0.5], [-1.9, -0.9], [7.9, 3.9], [3.0, -0.5]])
    assert np.all(min_signed_distance(list(scn.obstacles), outside) < 0)
    doc["robots"][0]["start"] = [-1.0, 2.0]
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc, str(tmp_path / "s.yaml"))
    assert err.value.problems == ["robot robot1: start [-1.0, 2.0] is outside the map's extent [0.0, 0.0, 6.0, 4.0]: "
                                  "unknown space, blocked"], err.value.problems
    # the README's template workspace left in a map scenario: the message says what the map spans
    doc["workspace"] = {"xmin": 0.0, "ymin": 0.0, "xmax": 3.0, "ymax": 3.0}
    with pytest.raises(ScenarioError) as err:
        parse_scenario(doc, str(tmp_path / "s.yaml"))
    assert any("outside the workspace [0.0, 0.0, 3.0, 3.0] (the map spans [0.0, 0.0, 6.0, 4.0]; without a workspace "
               "the map's extent is the workspace)" in p for p in err.value.problems), err.value.problems


# --------------------------------------------------------------------------- bad input found by fuzzing (F3, F12, F17)
@pytest.mark.parametrize("origin, said", [
    ([float("nan"), 0.0, 0.0], "origin: must be finite numbers [x, y, yaw], got [nan, 0.0, 0.0]"),
    ([float("inf"), 0.0, 0.0], "origin: must be finite numbers [x, y, yaw], got [inf, 0.0, 0.0]"),
    ([0.0, 0.0, float("nan")], "origin: must be finite numbers [x, y, yaw], got [0.0, 0.0, nan]"),  # not "yaw 0"
    ([0.0, 0.0], "origin: must be three numbers [x, y, yaw] in m, m, rad, got [0.0, 0.0]"),
    ([0.0, 0.0, 0.0, 1.0], "origin: must be three numbers [x, y, yaw] in m, m, rad, got [0.0, 0.0, 0.0, 1.0]"),
    (["-1.5", 0.0, 0.0], "origin: must be three numbers [x, y, yaw] in m, m, rad, got ['-1.5', 0.0, 0.0] "
                         "([0] '-1.5' is read as text, not a number: write it as -1.5, unquoted)"),
])
def test_a_map_origin_must_be_three_finite_numbers(tmp_path, capsys, origin, said):
    path = write_map(tmp_path, np.full((30, 40), 254), origin=origin)
    with pytest.raises(MapError) as err:
        load_map(path)
    assert err.value.problems == [said]
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: m\nmap: m.yaml\nrobots:\n  - {name: robot1, start: [2.0, -1.0], goal: [3.0, -0.5]}\n")
    from mrnav_sim.launch.bringup import main as bringup_main

    assert bringup_main([str(scenario), "--domain-id", "7", "--no-plots"]) == 2
    assert capsys.readouterr().err == f"bringup: invalid scenario {scenario}:\n  - map ({path}): {said}\n"


def test_map_yaml_numbers_and_keys_are_read_strictly(tmp_path):
    write_map(tmp_path, np.full((30, 40), 254))
    path = tmp_path / "m.yaml"
    text = path.read_text()
    path.write_text(text.replace("resolution: 0.1", "resolution: 1e-1"))
    assert load_map(path).resolution == 0.1  # a float in YAML 1.2
    path.write_text(text + "resolution: 0.05\n")
    with pytest.raises(MapError) as err:
        load_map(path)
    assert len(err.value.problems) == 1 and err.value.problems[0].startswith(
        "malformed YAML: key 'resolution' given twice (lines "), err.value.problems


def test_pgm_values_beyond_maxval_or_not_whole_numbers_are_refused(tmp_path):
    img = np.full((3, 4), 200)
    path = tmp_path / "m.pgm"
    write_pgm(path, img, plain=True)
    for token, said in (("999", "PGM value 999 at image row 2, column 3 is above the header's maxval 255"),
                        ("-3", "PGM value 7 (image row 2, column 3) is '-3', not a whole number from 0 to 255"),
                        ("2.5", "PGM value 7 (image row 2, column 3) is '2.5', not a whole number from 0 to 255"),
                        ("xyz", "PGM value 7 (image row 2, column 3) is 'xyz', not a whole number from 0 to 255")):
        bad = img.astype(object)
        bad[1, 2] = token
        path.write_bytes(b"P2\n4 3\n255\n" + "\n".join(" ".join(map(str, row)) for row in bad).encode())
        with pytest.raises(ValueError) as err:
            read_pgm(path)
        assert str(err.value) == f"{path}: {said}"
    write_pgm(path, np.full((3, 4), 100), maxval=99)  # a binary one too
    with pytest.raises(ValueError, match="PGM value 100 at image row 1, column 1 is above the header's maxval 99"):
        read_pgm(path)


def test_bytes_after_a_binary_pgms_pixels_are_refused(tmp_path):
    path = tmp_path / "m.pgm"
    write_pgm(path, np.full((3, 4), 200))
    path.write_bytes(path.read_bytes() + b"\n")  # a line end after the pixels is no harm
    assert read_pgm(path)[0].shape == (3, 4)
    path.write_bytes(path.read_bytes() + b"garbage")
    with pytest.raises(ValueError) as err:
        read_pgm(path)
    assert str(err.value) == f"{path}: 8 byte(s) after the 4 x 3 pixels the header gives (a wrong size in the header, " \
                             f"or a damaged file)"
