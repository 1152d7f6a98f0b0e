"""The track command reads a reference CSV saved with a UTF-8 byte-order mark (Excel's "CSV UTF-8")."""
from __future__ import annotations

import json

import numpy as np

from mrnav_controller.evaluation.reference_csv import read_reference, write_reference
from mrnav_controller.evaluation.track import main as track_main


def test_a_reference_with_a_byte_order_mark_is_tracked(tmp_path, capsys):
    k = np.arange(51)
    plain, marked = tmp_path / "ref.csv", tmp_path / "bom.csv"
    write_reference(plain, np.column_stack([0.01 * k, 0.1 * np.sin(0.02 * k)]), 0.1, yaw=0.02 * k)
    marked.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b"\n", b"\r\n"))  # as Excel saves it
    xy, dt, yaw = read_reference(marked)
    want = read_reference(plain)
    assert np.array_equal(xy, want[0]) and dt == want[1] and np.array_equal(yaw, want[2])
    out = tmp_path / "r.json"
    assert track_main(["--reference", str(marked), "--out", str(out)]) == 0
    assert json.loads(out.read_text())["steps"] == 50
    assert "header" not in capsys.readouterr().err
