"""Register mrnav's Python packages in the venv's ament index, as colcon installs an ament_python package.

``pip install -e`` (what ``make setup`` does, so that the sources stay editable) installs neither a setup.py's
``data_files`` nor its scripts into ``lib/<package>``. So ``ros2 pkg list`` would not show the packages, and
``ros2 run mrnav_sim sim_node`` and ``ros2 launch mrnav_sim mission.launch.py`` would not find them. This writes,
under the venv (the ament prefix; ``AMENT_PREFIX_PATH=<venv>``), for each package:

- ``share/ament_index/resource_index/packages/<package>`` (the empty marker file),
- ``share/<package>/package.xml`` (a link to the source's),
- ``lib/<package>/<executable>`` for each of its console scripts (a link to the venv's ``bin/<executable>``),

and ``share/mrnav_sim/launch/mission.launch.py`` (a link to ``launch/mission.launch.py``). Links, so that edits
of the sources show at once; run again (idempotent) after adding a console script.

Usage: ``python tools/ament_register.py [VENV]`` (default: the running interpreter's ``sys.prefix``).
"""
from __future__ import annotations

import importlib.metadata as md
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("mrnav_sim", "mrnav_planner", "mrnav_controller")
LAUNCH_FILES = {"mrnav_sim": ["launch/mission.launch.py"]}
"""Launch files of the repository installed as ``share/<package>/launch/<name>`` (``ros2 launch <package> <name>``)."""


def _link(target: Path, link: Path) -> None:
    """Make ``link`` a symbolic link to ``target`` (replacing what is there)."""
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.is_symlink() or link.exists():
        if link.is_symlink() and Path(os.readlink(link)) == target:
            return
        link.unlink()
    link.symlink_to(target)


def console_scripts(package: str) -> list:
    """Names of the console scripts the installed distribution ``package`` declares."""
    return sorted(ep.name for ep in md.distribution(package).entry_points if ep.group == "console_scripts")


def register(venv: Path) -> list:
    """Write the index entries of :data:`PACKAGES` under ``venv``; the paths written, relative to it.

    Raises
    ------
    FileNotFoundError
        When a package is not installed in the running interpreter, or a console script is not in ``venv/bin``.
    """
    venv = Path(venv).resolve()
    written = []
    for package in PACKAGES:
        marker = venv / "share" / "ament_index" / "resource_index" / "packages" / package
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
        written.append(marker)
        xml = venv / "share" / package / "package.xml"
        _link(ROOT / "src" / package / "package.xml", xml)
        written.append(xml)
        try:
            scripts = console_scripts(package)
        except md.PackageNotFoundError:
            raise FileNotFoundError(f"{package} is not installed in {sys.prefix} (run make setup)") from None
        for name in scripts:
            script = venv / "bin" / name
            if not script.is_file():
                raise FileNotFoundError(f"{script}: console script of {package} missing (run make setup)")
            _link(script, venv / "lib" / package / name)
            written.append(venv / "lib" / package / name)
        for launch_file in LAUNCH_FILES.get(package, []):
            target = venv / "share" / package / "launch" / Path(launch_file).name
            _link(ROOT / launch_file, target)
            written.append(target)
    return [p.relative_to(venv) for p in written]


def main(argv: list) -> int:
    venv = Path(argv[1]) if len(argv) > 1 else Path(sys.prefix)
    try:
        written = register(venv)
    except FileNotFoundError as exc:
        print(f"ament_register: {exc}", file=sys.stderr)
        return 1
    print(f"make setup: {', '.join(PACKAGES)} registered in the ament index of {venv} "
          f"({len(written)} entries: ros2 pkg, ros2 run, ros2 launch mrnav_sim mission.launch.py)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
