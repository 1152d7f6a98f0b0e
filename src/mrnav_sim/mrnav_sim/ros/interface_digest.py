"""A short digest of mrnav's own interfaces (mrnav_msgs), for launchers of one graph on several hosts.

Two hosts that run different versions of mrnav_msgs (a field added on one of them) do not exchange
those messages at all: DDS matches a reader and a writer only for the same type. The graph then
stands still with nothing said. Each launcher puts this digest into its ready message
(:func:`mrnav_sim.launch.mission_monitor.ready_ident`), and a launcher that sees another digest
refuses to start, naming both.
"""
from __future__ import annotations

import hashlib
from functools import lru_cache


def _types() -> list:
    import mrnav_msgs.action
    import mrnav_msgs.msg

    out = [getattr(mrnav_msgs.msg, name) for name in dir(mrnav_msgs.msg) if not name.startswith("_")]
    for name in dir(mrnav_msgs.action):
        action = getattr(mrnav_msgs.action, name)
        if not name.startswith("_") and hasattr(action, "Goal"):  # (the module also holds the parts' own types)
            out += [action.Goal, action.Result, action.Feedback]
    return [t for t in out if hasattr(t, "get_fields_and_field_types")]


@lru_cache(maxsize=1)
def interface_digest() -> str:
    """12 hex digits of a SHA-256 over every mrnav_msgs message's (and action part's) name, field names and field
    types: equal on two hosts exactly when their messages can match."""
    text = "\n".join(sorted(f"{t.__module__}.{t.__name__}: {sorted(t.get_fields_and_field_types().items())}"
                            for t in _types()))
    return hashlib.sha256(text.encode()).hexdigest()[:12]
