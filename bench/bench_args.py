"""Checks of the benchmarks' command-line values, made before anything runs (a bad value found after minutes of
work, or as a traceback, wastes the run)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional


def at_least(name: str, value, low) -> Optional[str]:
    """A problem when ``value`` (of option ``name``) is below ``low``."""
    return None if value >= low else f"{name} must be at least {low}, got {value}"


def writable_file(name: str, path) -> Optional[str]:
    """A problem when the file ``path`` (of option ``name``) cannot be written: a folder, or a missing or read-only
    folder to write it into."""
    if path is None:
        return None
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        return f"{name}: {p} is a folder"
    if not parent.is_dir():
        return f"{name}: no folder {parent} to write {p.name} into"
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        return f"{name}: {p} is not writable"
    return None


def refused(problems) -> bool:
    """Print the problems (``error: ...`` on stderr, one a line); True when there were any (exit 2)."""
    import sys

    problems = [p for p in problems if p]
    for p in problems:
        print(f"error: {p}", file=sys.stderr)
    return bool(problems)
