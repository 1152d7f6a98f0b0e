"""The scenario of a command, given as its first argument or with ``--scenario`` (pure, argparse).

``python -m mrnav_planner.plan config/dense_room.yaml --out p.json`` and ``python -m mrnav_sim.bringup
config/dense_room.yaml`` read as the ``--scenario`` forms do; both forms at once must name the same file.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional


def add_scenario_args(parser: argparse.ArgumentParser, help_text: str, default: Optional[Path] = None) -> None:
    """Add the optional first argument ``SCENARIO`` and ``--scenario`` (both ``help_text``; ``default`` when neither
    is given, else one is required)."""
    parser.add_argument("scenario_file", nargs="?", type=Path, default=None, metavar="SCENARIO",
                        help=f"{help_text} (or --scenario)")
    parser.add_argument("--scenario", type=Path, default=None, help=help_text)
    parser.set_defaults(scenario_default=default)


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file (``./x/../x.yaml`` and an absolute path to it too; a missing file only
    by the same resolved path, so that the loader names it)."""
    try:
        return a.samefile(b)
    except OSError:
        return a.resolve() == b.resolve()


def resolve_scenario(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Path:
    """The scenario file the arguments name (stored back in ``args.scenario``); a usage error (exit 2) when none
    is given and there is no default, or when the first argument and ``--scenario`` differ."""
    given = [p for p in (args.scenario_file, args.scenario) if p is not None]
    if len(given) == 2 and not _same_file(Path(given[0]), Path(given[1])):
        parser.error(f"two scenarios given: {given[0]} and --scenario {given[1]}; give one")
    if not given and args.scenario_default is None:
        parser.error("a scenario YAML file is needed: give it as the first argument or with --scenario")
    args.scenario = given[0] if given else args.scenario_default
    return args.scenario
