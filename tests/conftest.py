"""Shared pytest fixtures: every ROS test runs on its own ROS_DOMAIN_ID, discovery on localhost."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    """A ROS domain id held by this test process for the whole session (see mrnav_sim.domain)."""
    from mrnav_sim.domain import pick_domain_id

    domain_id = pick_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return domain_id


@pytest.fixture(scope="session")
def ros_env(ros_domain_id: int) -> dict:
    """Environment for child processes started by a test: same private domain, unbuffered output."""
    from mrnav_sim.domain import ros_environment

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
