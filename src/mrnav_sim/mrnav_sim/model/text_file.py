"""Read a UTF-8 text input file and say in words why it cannot be read (no ROS, no traceback)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional


def read_text(path: Path) -> tuple[Optional[str], Optional[str]]:
    """``(text, None)`` for a readable UTF-8 file, ``(None, problem)`` otherwise (missing, unreadable, binary)."""
    if str(path) in ("", "."):  # (Path('') is '.', the current folder: said as what it is)
        return None, "is an empty path; give a file name"
    try:
        return Path(path).read_text(encoding="utf-8"), None
    except FileNotFoundError:
        return None, "file not found"
    except IsADirectoryError:
        return None, "is a directory, not a file"
    except (OSError, UnicodeDecodeError) as exc:
        return None, f"cannot read file: {exc}"
