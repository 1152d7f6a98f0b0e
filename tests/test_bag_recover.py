"""A bag never closed (the launcher killed by SIGKILL) recovered: the MCAP records read as rosbags reads them, a
bag cut off anywhere gives back exactly the messages of its complete chunks, and ``report --recover`` re-makes the
run's results up to the kill. The killed run is made from a whole run's bag cut short, and by killing a launcher."""
from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import time
from collections import Counter

import pytest

from conftest import REPO
from test_bag import bag_run  # noqa: F401 (a fixture)

HANG_GUARD = 240.0  # [s] only bounds a hang


@pytest.fixture(scope="module")
def whole_run(bag_run):
    """A whole run of the paper mission (test_bag's, made once for this module)."""
    return bag_run[0]


def _rosbags_messages(bag) -> Counter:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        return Counter((c.topic, t, bytes(raw)) for c, t, raw in reader.messages())


def _salvaged(salvage) -> Counter:
    topics = {cid: ch[1] for cid, ch in salvage.channels.items()}
    return Counter((topics[cid], t, data) for cid, t, data in salvage.messages)


def _chunks(bag) -> list:
    """(start, end) byte offsets of the top-level chunk records of the MCAP file ``bag``, in file order."""
    import struct

    from mrnav_sim.record.bag_recover import MAGIC, OP_CHUNK, OP_DATA_END

    data = bag.read_bytes()
    at, out = len(MAGIC), []
    while at + 9 <= len(data):
        op = data[at]
        (length,) = struct.unpack_from("<Q", data, at + 1)
        if op == OP_CHUNK:
            out.append((at, at + 9 + length))
        if op == OP_DATA_END:
            break
        at += 9 + length
    return out


def _odometry_before(data: bytes, end: int, tmp_path) -> int:
    """How many /robot1/odom messages the bag ``data`` holds in its complete records before byte ``end``."""
    from mrnav_sim.record.bag_recover import salvage_mcap

    part = tmp_path / "part.mcap"
    part.write_bytes(data[:end])
    return sum(1 for topic, _t, _d in _salvaged(salvage_mcap(part)) if topic == "/robot1/odom")


def _killed_copy(run, tmp_path, keep: "float | str"):
    """The run folder as a SIGKILL would leave it: no metadata.yaml, no summary, the file cut mid-record, no
    results of the launcher. ``keep``: the fraction of the bag's bytes kept, or "early" / "late" to cut it in the
    middle of a chunk: the first or the last cut that gives back more than 12 odometry samples of robot1 and loses
    at least 40 of them. (Chunks close by size or every 2 s of wall time: a fraction of the file lands
    before or after a chunk's end by how fast the machine ran the mission, and the bag records past the
    mission's end.)"""
    killed = tmp_path / "killed"
    killed.mkdir()
    for name in ("scenario.yaml", "plan.json", "nodes.json"):
        shutil.copy(run / name, killed / name)
    (killed / "bag").mkdir()
    data = (run / "bag" / "bag.mcap").read_bytes()
    if isinstance(keep, str):
        chunks = _chunks(run / "bag" / "bag.mcap")
        assert len(chunks) >= 2, chunks  # (the paper mission's bag: about 3 MB in chunks of about 1 MB)
        # cut in chunk k: chunks 0 .. k - 1 complete, with kept[k - 1] of robot1's odometry samples
        kept = [_odometry_before(data, c[1], tmp_path) for c in chunks[:-1]]
        whole = _odometry_before(data, len(data), tmp_path)
        # the cuts that give back more than 12 samples and lose at least 4 s of them (the bag records past the
        # mission's end too): a chunk holds at most 1 MB, a third of the bag, so there are some
        cuts = [q + 1 for q, n in enumerate(kept) if 12 < n <= whole - 40]
        assert cuts, (kept, whole)
        k = cuts[0] if keep == "early" else cuts[-1]
        start, end = chunks[k]
        cut = (start + end) // 2
    else:
        cut = int(len(data) * keep) + 3  # +3: mid-record
    (killed / "bag" / "bag.mcap").write_bytes(data[:cut])
    return killed


def test_every_record_of_a_closed_bag_is_read_as_rosbags_reads_it(whole_run):
    from mrnav_sim.record.bag_recover import salvage_mcap

    salvage = salvage_mcap(whole_run / "bag" / "bag.mcap")
    assert salvage.stop == "" and salvage.messages
    assert _salvaged(salvage) == _rosbags_messages(whole_run / "bag")
    names = {ch[1]: salvage.schemas[ch[0]][0] for ch in salvage.channels.values()}
    assert names["/robot1/odom"] == "nav_msgs/msg/Odometry" and names["/mrnav/fleet_step"] == "mrnav_msgs/msg/FleetStep"


@pytest.mark.parametrize("keep", ["early", "late"])
def test_a_cut_bag_gives_back_the_messages_of_its_complete_chunks_and_the_results_up_to_there(
        whole_run, python_exe, tmp_path, keep):
    from mrnav_sim.record.bag_recover import salvage_mcap

    killed = _killed_copy(whole_run, tmp_path, keep)
    cut = salvage_mcap(killed / "bag" / "bag.mcap")
    everything = _rosbags_messages(whole_run / "bag")
    got = _salvaged(cut)
    assert cut.stop == "a record cut off" and 0 < sum(got.values()) < sum(everything.values())
    assert not got - everything  # nothing made up: every message recovered is one of the run's, bytes and time
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(killed)], capture_output=True, text=True,
                          timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 2 and "--recover" in proc.stderr  # the way out is named
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(killed), "--recover", "--no-plots"],
                          capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"recovered {sum(got.values())} messages" in proc.stdout
    assert (killed / "bag.unclosed" / "bag.mcap").read_bytes() == (whole_run / "bag" / "bag.mcap").read_bytes()[
        :(killed / "bag.unclosed" / "bag.mcap").stat().st_size]  # the original kept as it was
    assert _rosbags_messages(killed / "bag") == got  # the new bag: indexed, with metadata.yaml, the same messages
    metrics = json.loads((killed / "report" / "metrics.json").read_text())
    launcher = json.loads((whole_run / "metrics.json").read_text())
    assert 0 < metrics["sim_time_s"] < launcher["sim_time_s"]
    assert "killed" in metrics["failures"]["mission"]  # a dict, part or robot -> message, as the launcher's
    assert metrics["wall_time_s"] is None and metrics["real_time_factor"] is None  # not known, not 0
    assert {r["name"] for r in metrics["robots"] if not r["reached_goal"]} <= set(metrics["failures"])
    for r in launcher["robots"]:  # every step recovered is the launcher's row, exactly
        with open(killed / "report" / f"{r['name']}.csv") as f:
            rows = list(csv.reader(f))
        with open(whole_run / f"{r['name']}.csv") as f:
            full = list(csv.reader(f))
        assert 10 < len(rows) < len(full) and rows == full[:len(rows)], r["name"]


def test_recover_refuses_a_closed_bag_and_a_second_recovery(whole_run, python_exe, tmp_path):
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(whole_run), "--recover", "--out",
                           str(tmp_path / "r")], capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 2 and "nothing to recover" in proc.stderr
    killed = _killed_copy(whole_run, tmp_path, 0.5)
    (killed / "bag.unclosed").mkdir()
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(killed), "--recover"], capture_output=True,
                          text=True, timeout=HANG_GUARD, cwd=REPO)
    assert proc.returncode == 2 and "bag.unclosed exists" in proc.stderr
    assert (killed / "bag" / "bag.mcap").is_file() and not (killed / "bag" / "metadata.yaml").exists()


def test_a_launcher_killed_by_sigkill_leaves_a_bag_report_recovers(python_exe, ros_env, ros_domain_id, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id",
                             str(ros_domain_id), "--realtime", "--no-plots", "--quiet"], env=ros_env, cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + HANG_GUARD
        mcap = out / "bag" / "bag.mcap"
        sizes = {0}
        while len(sizes) < 4:  # three flushes (2 s each, well before a chunk of 1 MB is full): the mission runs
            assert proc.poll() is None and time.monotonic() < deadline, "the run ended before its bag grew"
            time.sleep(0.2)
            sizes.add(mcap.stat().st_size if mcap.is_file() else 0)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the launcher and every node it started
        proc.wait(timeout=30)
    assert not (out / "bag" / "metadata.yaml").exists() and not (out / "metrics.json").exists()
    rec = subprocess.run([python_exe, "-m", "mrnav_sim.report", str(out), "--recover", "--no-plots"],
                         capture_output=True, text=True, timeout=HANG_GUARD, cwd=REPO)
    assert rec.returncode == 0, rec.stdout + rec.stderr
    metrics = json.loads((out / "report" / "metrics.json").read_text())
    assert metrics["sim_time_s"] > 0.0 and len(metrics["robots"]) == 3


def test_what_was_written_is_on_disk_after_a_flush_before_any_chunk_is_full(tmp_path):
    # the first chunk (1 MB) stayed in memory: a launcher killed in the first 15 s of a realtime run left 0 bytes
    from mrnav_sim.record.bag_file import BagWriter
    from mrnav_sim.record.bag_recover import salvage_mcap

    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/chatter", "std_msgs/msg/String")
    data = bytes([0, 1, 0, 0, 4, 0, 0, 0]) + b"abc\x00"  # CDR of std_msgs/String "abc"
    for k in range(100):
        writer.write("/chatter", 1000 + k, data)
    writer.flush()
    first = salvage_mcap(tmp_path / "bag" / "bag.mcap")  # read while the writer is open, as after a kill
    assert len(first.messages) == 100 and first.stop == ""
    writer.write_many(["/chatter"] * 50, 5000, [data] * 50)
    writer.flush()
    writer.flush()  # nothing new: no empty chunk
    again = salvage_mcap(tmp_path / "bag" / "bag.mcap")
    assert [t for _, t, _ in again.messages] == [1000 + k for k in range(100)] + [5000] * 50
    writer.close()
    assert len(salvage_mcap(tmp_path / "bag" / "bag.mcap").messages) == 150  # and the closed file reads the same


def test_a_recorder_that_fails_fails_the_run(tmp_path, python_exe, ros_env, ros_domain_id):
    """The recorder stopped on an error (an IndexError of a batch's rows) and the bag lost every per-step topic,
    yet the run said MISSION COMPLETE with exit 0 and a note: it is a failure now, in metrics.json too."""
    import json
    import os
    import subprocess

    from conftest import REPO

    shim = tmp_path / "shim"  # the launcher's recorder breaks on its first batch of rows
    shim.mkdir()
    (shim / "sitecustomize.py").write_text(
        "import mrnav_sim.record.batch_rows as b\n"
        "def broken(self, batch, robots=None):\n"
        "    raise IndexError('a test breaks the recorder')\n"
        "b.RowSerializer.rows = broken\n")
    env = dict(ros_env, PYTHONPATH=os.pathsep.join(filter(None, [str(shim), ros_env.get("PYTHONPATH")])))
    out = tmp_path / "run"
    proc = subprocess.run([python_exe, "-m", "mrnav_sim.bringup", "--out", str(out), "--domain-id", str(ros_domain_id),
                           "--no-plots", "--quiet"], env=env, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    failures = json.loads((out / "metrics.json").read_text())["failures"]
    assert failures["bag"].startswith("the recorder failed: IndexError('a test breaks the recorder')"), failures
    assert "MISSION FAILED" in proc.stdout and "MISSION COMPLETE" not in proc.stdout
