"""What the launcher looks for on the ROS graph before it starts simulated time: another graph's publishers on its
topics, and (a split graph) the parts another launcher runs.

Each function takes the launcher's node (any rclpy node on the run's domain) and what the run is; no state.
"""
from __future__ import annotations

from typing import Sequence

from mrnav_sim.launch.graph_layout import PARTS
from mrnav_sim.ros import topics

PART_NAMES = {"planner": "planner", "sim": "simulator", "controllers": "controller"}
"""How a part of the graph (``--only``) is named in the launcher's messages."""


def foreign_publishers(node, robots: Sequence[str], pids: Sequence[int]) -> list[str]:
    """Publishers on the topics of a graph of ``robots`` that are none of the processes ``pids`` (the launcher's own
    and those it started): another graph shares the domain. One line per such topic, naming the nodes.

    Told apart by the process id in each publisher's DDS GID (:mod:`mrnav_sim.ros.graph_identity`).
    """
    from mrnav_sim.ros.graph_identity import is_foreign

    out = []
    for name in topics.graph_topics(robots):
        others = [p for p in node.get_publishers_info_by_topic(name) if is_foreign(p.endpoint_gid, pids)]
        if others:
            out.append(f"{name} is published by " + ", ".join(
                "a node not yet named" if p.node_name.startswith("_NODE_NAME_UNKNOWN")
                else f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in others) + ", not started by this run")
    return out


def absent_parts(node, robots: Sequence[str], only: Sequence[str]) -> list[str]:
    """The parts of the graph of ``robots`` that another launcher runs (those not in ``only``) of which nothing is
    seen yet: no planner publishing the first robot's plan, no simulator publishing its status, no controller
    publishing a status. Their names (:data:`PART_NAMES`), in the order of ``PARTS``."""
    seen = {"planner": lambda: node.count_publishers(f"/{robots[0]}/{topics.PLAN}") > 0,
            "sim": lambda: node.count_publishers(topics.SIM_STATUS) > 0,
            "controllers": lambda: any(node.count_publishers(f"/{r}/{topics.CONTROLLER_STATUS}") > 0 for r in robots)}
    return [PART_NAMES[part] for part in PARTS if part not in only and not seen[part]()]
