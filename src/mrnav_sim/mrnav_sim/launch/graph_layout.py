"""Which node processes a launcher starts: the parts of the graph it owns, composed into processes.

Pure (no ROS): takes the per-node :class:`~mrnav_sim.launch.processes.NodeSpec` list
of a mission (planner, simulator, one controller per robot) and returns the
process specs, for

- ``parts`` (``--only``): the subset of ``planner``, ``sim``, ``controllers``
  this host starts (the rest runs elsewhere on the same ROS domain);
- ``robots`` (``--robots``): the robots whose controllers this host starts;
- ``compose`` (``--compose``): ``none`` one process per node; ``controllers``
  every controller node in one container process (:mod:`mrnav_sim.ros.container`),
  planner and simulator alone; ``all`` every node in one container process.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

from mrnav_sim.ros.container import NODE_MODULES, Member, write_spec
from mrnav_sim.launch.processes import NodeSpec

PARTS = ("planner", "sim", "controllers")
COMPOSE_MODES = ("none", "controllers", "all")
DEFAULT_COMPOSE = "all"  # fastest and smallest measured at every robot count (docs/scale.md, bench/graph.py)
CONTAINER_MODULE = "mrnav_sim.ros.container"
_KIND_OF_MODULE = {module: kind for kind, module in NODE_MODULES.items()}


def part_of(spec: NodeSpec) -> str:
    """``planner``, ``sim`` or ``controllers``: the part of the graph a per-node spec belongs to."""
    kind = _KIND_OF_MODULE[spec.module]
    return "controllers" if kind == "controller" else kind


def select(specs: Sequence[NodeSpec], parts: Sequence[str] = PARTS,
           robots: Optional[Sequence[str]] = None) -> list[NodeSpec]:
    """The specs of the given parts; controllers only of ``robots`` (None: every robot)."""
    return [s for s in specs if part_of(s) in parts and (s.robot is None or robots is None or s.robot in robots)]


def compose(specs: Sequence[NodeSpec], mode: str, spec_dir: Path) -> list[NodeSpec]:
    """Group per-node specs into processes (see the module docstring); writes the container's spec file.

    A container is critical when one of its nodes is; its ``robots`` are the robots of its controllers.
    """
    if mode not in COMPOSE_MODES:
        raise ValueError(f"compose mode {mode!r}: one of {', '.join(COMPOSE_MODES)}")
    if mode == "none":
        return list(specs)
    grouped = [s for s in specs if mode == "all" or part_of(s) == "controllers"]
    if not grouped:
        return list(specs)
    rest = [s for s in specs if s not in grouped]
    name = "controllers" if mode == "controllers" else "graph"
    path = Path(spec_dir) / f"{name}.json"
    write_spec(path, [Member(s.name, _KIND_OF_MODULE[s.module], list(s.ros_args), s.robot, s.critical)
                      for s in grouped])
    robots = tuple(s.robot for s in grouped if s.robot)
    container = NodeSpec(name, CONTAINER_MODULE, (), robot=None, critical=any(s.critical for s in grouped),
                         args=("--spec", str(path)), robots=robots, members=tuple(s.name for s in grouped))
    return rest + [container]
