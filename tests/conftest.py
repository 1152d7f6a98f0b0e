"""Shared pytest fixtures: every test module that uses ROS runs on its own ROS_DOMAIN_ID, discovery on localhost."""
from __future__ import annotations

import os
import random
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"

os.environ.setdefault("MPLBACKEND", "Agg")

_RECENT_DOMAINS: list[int] = []


@pytest.fixture(scope="module")
def ros_domain_id():
    """A ROS domain id held by this test process for one test module (see mrnav_sim.ros.domain).

    One domain per module: a node or process a module leaves behind (a leaked participant, a
    process still shutting down) cannot deliver messages to the next module's tests.
    """
    from mrnav_sim.ros.domain import claim_domain_id, domain_range, held_here, release_domain_id

    # Never the domain of the last few modules: their processes may still be on their way out (unless the range,
    # MRNAV_DOMAIN_IDS, holds no other); never one this process holds for something else (a module's own pick)
    lo, hi = domain_range()
    free = [d for d in range(lo, hi + 1) if d not in held_here()]
    ids = [d for d in free if d not in _RECENT_DOMAINS[-8:]] or free
    random.Random(os.getpid() * 7919 + len(_RECENT_DOMAINS)).shuffle(ids)
    domain_id = next((d for d in ids if claim_domain_id(d)), None)
    if domain_id is None:
        raise RuntimeError(f"no free ROS_DOMAIN_ID in {lo}..{hi}: every one is held by another mrnav run")
    _RECENT_DOMAINS.append(domain_id)
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    yield domain_id
    release_domain_id(domain_id)


@pytest.fixture(scope="module")
def ros_env(ros_domain_id: int) -> dict:
    """Environment for child processes started by a test: same private domain, unbuffered output."""
    from mrnav_sim.ros.domain import ros_environment

    return ros_environment(ros_domain_id)


@pytest.fixture(scope="session")
def python_exe() -> str:
    """The venv's Python, used to start node processes (the ROS wheels need it)."""
    return sys.executable


@pytest.fixture
def rclpy_context(ros_domain_id: int):
    """A private, initialised rclpy context on the test's domain; shut down after the test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    if ctx.ok():
        rclpy.shutdown(context=ctx)
