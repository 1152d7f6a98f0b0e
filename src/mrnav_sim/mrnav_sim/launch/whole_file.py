"""Output files written whole or not at all: a full disk or a crash mid-write leaves the file as it was before,
never a truncated one that a later reader would take for a result.

:func:`written_whole` gives a temporary path beside the output (same folder, same suffix: matplotlib picks the
figure's format from it) and, once the caller has written it, renames it onto the output in one step; on any error
the temporary file is removed and the error goes on. An output that exists and is not a regular file (``/dev/null``,
``/dev/full``, a FIFO) is written in place: renaming onto it would replace the device or the pipe.
"""
from __future__ import annotations

import contextlib
import os
import stat
from pathlib import Path
from typing import Iterator


@contextlib.contextmanager
def written_whole(path) -> Iterator[Path]:
    """The path to write ``path``'s content to (see the module docstring)."""
    out = Path(path)
    try:
        special = not stat.S_ISREG(os.stat(out).st_mode)
    except FileNotFoundError:
        special = False
    if special:
        yield out
        return
    tmp = out.with_name(f".{out.stem}.partial-{os.getpid()}{out.suffix}")
    try:
        yield tmp
        os.replace(tmp, out)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_whole(path, text: str) -> None:
    """``path`` written with ``text`` (UTF-8) whole or not at all."""
    with written_whole(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
