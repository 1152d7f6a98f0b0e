"""Output paths checked before any work: folders that hold a run, files that cannot be written (pure).

Every command that writes results calls these first, so that a bad path ends with one message
(exit 2) instead of a traceback after the work is done.
"""
from __future__ import annotations

from datetime import datetime
import hashlib
import os
import re
import shutil
from pathlib import Path
from typing import Optional

FIGURES = ("fig07_plan.png", "fig12_paths.png", "fig13_15_errors.png", "fig16_wheel_speeds.png", "safety.png")
"""The figures of a run and of its report (:func:`mrnav_sim.launch.report_plots.write_figures`)."""
REPORT_FILES = ("metrics.json", *FIGURES)
"""Files of a report (``python -m mrnav_sim.report``), beside one ``<robot>.csv`` per robot of its metrics."""
FAILURE_FILE, FAILURE_FIGURE = "plan_failure.json", "plan_failure.png"
"""A failed plan's report, written by the planner node beside ``plan.json``, and ``bringup``'s figure of it
(:mod:`mrnav_sim.launch.plan_failure`)."""
RUN_FILES = ("plan.json", "nodes.json", "scenario.yaml", "map.yaml", "map.pgm", FAILURE_FILE, FAILURE_FIGURE,
             *REPORT_FILES)
"""Files of a run in its output folder, beside one ``<robot>.csv`` per robot (``map.yaml`` and ``map.pgm`` the copy
of its scenario's map)."""
RUN_FOLDERS = ("logs", "bag", "report", "bag.unclosed", ".bag.recovering")
"""Folders of a run: ``logs/``, ``bag/``, ``report/`` (what ``python -m mrnav_sim.report`` re-made from its bag by
default), ``bag.unclosed/`` (the bag ``report --recover`` recovered from)."""


class OutputError(Exception):
    """An output path that cannot be used (message for the user)."""


RUN_NAME_MAX = 60
"""Most characters of the scenario's name in a default run folder's name (``runs/<date>-<time>-<name>``): a longer
name is cut, with a digest of the whole, so that the folder's name stays far within the 255 bytes a file name may
have."""


def default_run_folder(scenario_name: str, root: Path = Path("runs"), now: Optional[datetime] = None) -> Path:
    """``runs/<date>-<time>-<scenario>``, with ``-2``, ``-3``... when two runs start in the same second.

    In the folder's name every character of the scenario name but letters, digits, ``.``, ``_`` and ``-`` becomes
    ``_`` (a space or a ``/`` in a scenario's name made an awkward or a nested folder); a name longer than
    :data:`RUN_NAME_MAX` is cut to its first characters and 6 hex digits of its SHA-1 (two long names alike at the
    start still make two names).
    """
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", scenario_name).strip(".") or "scenario"
    if len(safe) > RUN_NAME_MAX:
        digest = hashlib.sha1(scenario_name.encode("utf-8", "surrogatepass")).hexdigest()[:6]
        safe = f"{safe[:RUN_NAME_MAX - 7].rstrip('.')}-{digest}"
    base = Path(root) / f"{(now or datetime.now()):%Y%m%d-%H%M%S}-{safe}"
    out, n = base, 1
    while os.path.exists(out):
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def robot_csvs(folder: Path) -> list[Path]:
    """The ``<robot>.csv`` files of an earlier run or report in ``folder``: one per robot its ``metrics.json`` (else
    its ``scenario.yaml``) names; no other CSV (a user's own) is one of them."""
    import json

    import yaml

    names: list = []
    try:
        names = [r["name"] for r in json.loads((folder / "metrics.json").read_text())["robots"]]
    except (OSError, ValueError, KeyError, TypeError):
        try:
            names = [r["name"] for r in yaml.safe_load((folder / "scenario.yaml").read_text())["robots"]]
        except (OSError, yaml.YAMLError, KeyError, TypeError):
            pass
    return [folder / f"{n}.csv" for n in names if isinstance(n, str) and "/" not in n and (folder / f"{n}.csv").is_file()]


def run_files(folder: Path, keep=(), files=RUN_FILES, folders=RUN_FOLDERS) -> list[Path]:
    """The files and folders of an earlier run (of ``files`` and ``folders``, and its robots' CSVs) that ``folder``
    holds, but for the paths ``keep``."""
    folder = Path(folder)
    kept = {Path(p).resolve() for p in keep if p is not None}
    found = [folder / name for name in files if (folder / name).is_file()] + robot_csvs(folder)
    found += [folder / d for d in folders if (folder / d).exists()]
    return [p for p in found if p.resolve() not in kept]


def clear_report(folder: Path) -> None:
    """Delete an earlier report's files in ``folder`` (:data:`REPORT_FILES`, its robots' CSVs); nothing else."""
    for p in run_files(folder, files=REPORT_FILES, folders=()):
        p.unlink()


def writable_dir(folder: Path, what: str = "--out") -> Path:
    """Create ``folder`` (with parents) and make sure files can be written there (OutputError otherwise)."""
    folder = Path(folder)
    if os.path.exists(folder) and not folder.is_dir():  # (os.path: a name too long is no traceback on Python 3.11)
        raise OutputError(f"{what} {folder} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{what} {folder}: cannot create the folder: {exc.strerror or exc}") from None
    probe = folder / ".mrnav-write-probe"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"{what} {folder}: cannot write there: {exc.strerror or exc}") from None
    return folder


def prepare_output_dir(folder: Path, overwrite: bool, what: str = "--out", keep=()) -> Path:
    """Create ``folder`` (with parents) for a run's results; clear an earlier run's files with ``overwrite``.

    ``keep`` names the command's input files: one inside ``folder`` (a run's ``scenario.yaml`` run again into its
    own folder, its ``map.yaml``) is neither a sign of an earlier run nor deleted.

    Raises
    ------
    OutputError
        The folder cannot be created or written, is a file, or holds a run and ``overwrite`` is False.
    """
    folder = Path(folder)
    folder = writable_dir(folder, what)
    old = run_files(folder, keep)
    if old and not overwrite:
        names = ", ".join(p.name + ("/" if p.is_dir() else "") for p in old[:6]) + (", ..." if len(old) > 6 else "")
        raise OutputError(f"{what} {folder} already holds a run ({names}); choose another folder or pass "
                          f"--overwrite to replace it")
    for p in old:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()
    return folder


FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""Figure file formats the commands write (matplotlib's, the ones worth offering)."""


def output_file_problem(path, suffixes: tuple = ()) -> Optional[str]:
    """Why ``path`` cannot be an output file (None when it can, or when it is None): a folder, under a file, or
    with a suffix not in ``suffixes`` (when given: lower case, with the dot). Folders that do not exist yet are
    no problem: the commands create them (:func:`check_output_file`)."""
    if path is None:
        return None
    if str(path) == "":
        return "is empty; give a file name"
    if str(path) == "-":  # (written as a file named '-', not to standard output)
        return "'-' is not standard output here; give a file name"
    if str(path).endswith(("/", os.sep)):  # (Path drops the slash: a file of the folder's name was written)
        return "ends with '/', a folder; give a file name"
    p = Path(path)
    if p.is_dir():
        return "is a directory; give a file name"
    above = next((q for q in p.parents if q.exists()), None)
    if above is not None and not above.is_dir():
        return f"{above} is a file, not a folder"
    if suffixes and p.suffix.lower() not in suffixes:
        kind = "figure format" if set(suffixes) <= set(FIGURE_SUFFIXES) else "file format"
        return f"unknown {kind} {p.suffix or '(none)'!r}; use one of {', '.join(suffixes)}"
    return None


def _file_id(path) -> tuple:
    """(device, inode) of the existing file ``path``, () when there is none."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return ()
    return (st.st_dev, st.st_ino)


def check_output_files(outputs, inputs=()) -> list:
    """Check a command's output files before its work: every ``(flag, path, suffixes)`` of ``outputs`` (a path
    None is skipped) is first checked by :func:`output_file_problem`, and only when all pass is each made sure to
    be writable by :func:`check_output_file` (which creates its folder): a refused path creates no folder for
    the others. No output may be one of the command's ``inputs`` (``(flag, path)`` pairs, a path None skipped):
    writing it would destroy what the command read.

    Returns
    -------
    list of Path
        The folders it created (the topmost new one of each path), for :func:`remove_new_folders` when the
        command fails before it writes.

    Raises
    ------
    OutputError
        Naming the flag and the path, for the first that cannot be written (the folders made for the ones
        before it are removed again), or the two flags that name the same file, or the output and the input
        it would overwrite.
    """
    outputs = [(flag, path, suffixes) for flag, path, suffixes in outputs if path is not None]
    read = {os.path.realpath(path): flag for flag, path in inputs if path is not None}
    same = {_file_id(path): flag for flag, path in inputs if path is not None and _file_id(path)}  # hard links too
    for flag, path, _ in outputs:
        what = read.get(os.path.realpath(path)) or same.get(_file_id(path))
        if what:
            raise OutputError(f"{flag} {path} is the {what} file: it would be overwritten")
    for flag, path, suffixes in outputs:
        problem = output_file_problem(path, suffixes)
        if problem:
            raise OutputError(f"{flag} {path}: {problem}")
    seen: dict = {}
    for flag, path, _ in outputs:  # two outputs in one file: the later would overwrite the earlier
        key = os.path.realpath(os.path.abspath(path))
        if key in seen:
            raise OutputError(f"{seen[key]} and {flag} name the same file {path}: give each its own")
        seen[key] = flag
    made: list = []
    try:
        for flag, path, _ in outputs:
            missing = [q for q in Path(path).parents if not q.exists()]
            check_output_file(Path(path), flag)
            if missing:
                made.append(missing[-1])
    except OutputError:
        remove_new_folders(made)
        raise
    return made


def remove_new_folders(folders) -> None:
    """Remove the ``folders`` (:func:`check_output_files`' answer) and the folders under them, where all are empty."""
    for top in reversed(list(folders)):
        top = Path(top)
        if not top.is_dir():
            continue
        for folder in sorted((q for q in top.rglob("*") if q.is_dir()), key=lambda q: len(q.parts), reverse=True):
            if not any(folder.iterdir()):
                folder.rmdir()
        if not any(top.iterdir()):
            top.rmdir()


def check_output_file(path: Path, what: str) -> Path:
    """Make sure ``path`` can be written (its folder is created if needed); nothing is left behind.

    Raises
    ------
    OutputError
        When the path is a folder, lies under a file, or the file cannot be created.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{what} {path} is a folder, not a file")
    above = next((p for p in path.parents if p.exists()), None)
    if above is not None and not above.is_dir():
        raise OutputError(f"{what} {path}: {above} is a file, not a folder")
    existed = path.exists()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "a"):
            pass
    except OSError as exc:
        raise OutputError(f"{what} {path}: cannot write the file: {exc.strerror or exc}") from None
    if not existed:
        path.unlink()
    return path
