"""Command: ``python -m mrnav_planner.plan --scenario FILE --out paths.json [--seed N] [--plot FIG.png]
[--fleet-plot FIG.png] [--params planner.yaml]`` (``--out`` may be left out where a figure is asked for).

``--params`` reads planner parameters (those of ``planner_node``, :class:`.config.PlannerConfig`) from a ROS 2
parameters file such as ``config/planner.yaml`` (its ``/**`` and ``planner_node`` sections' ``ros__parameters``,
the node's own overriding ``/**``, as the node reads them; other nodes' sections are ignored) or a plain mapping;
parameters it does not name keep their defaults.

Exit codes: 0 success; 2 invalid scenario (every problem printed); 3 some robot
has no path, or robots cannot get past each other (the message names them, the
place and why; ``--plot`` and ``--fleet-plot`` then show where and between whom,
:mod:`mrnav_sim.launch.plan_failure`). On long work a ``plan: ...`` progress line is printed about once
a second. The JSON layout is in
:mod:`mrnav_planner.report`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mrnav_sim.launch.output_dir import FIGURE_SUFFIXES, OutputError, check_output_files, remove_new_folders
from mrnav_sim.launch.scenario_arg import add_scenario_args, resolve_scenario
from mrnav_sim.launch.whole_file import written_whole
from mrnav_sim.model.scenario import ScenarioError, load_scenario

from .config import PlannerConfig
from .planner import PlanningError, plan
from .report import write_plan
from .path.solo import shown_notes

EXIT_OK, EXIT_INVALID, EXIT_NO_PATH = 0, 2, 3


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


NODE_SECTIONS = ("/**", "planner_node", "/planner_node")
"""The sections of a ROS 2 parameters file that apply to the planner node, the later ones overriding the earlier."""


def planner_config(path: str | None, solo_workers: int | None = None) -> PlannerConfig:
    """The planner parameters of the file ``path`` (see the module docstring; None: the defaults), with
    ``solo_workers`` when given (the command's option wins over the file). Raises ValueError naming what is wrong."""
    import dataclasses

    import yaml

    from mrnav_sim.model.yaml_file import load_yaml

    values: dict = {}
    if path is not None:
        try:  # (as the scenario: a key given twice refused, YAML 1.2 numbers)
            doc = load_yaml(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise ValueError(f"cannot read {path}: {exc.strerror or exc}") from None
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: malformed YAML: {exc}") from None
        if isinstance(doc, dict) and doc and all(isinstance(v, dict) and "ros__parameters" in v for v in doc.values()):
            # a ROS 2 parameters file: the sections that apply to the planner node, merged as the node reads them
            # ('/**' for every node, then the node's own); other nodes' sections are not the planner's
            sections = [k for k in NODE_SECTIONS if k in doc]
            if not sections:
                raise ValueError(f"{path}: a ROS 2 parameters file with no section for the planner node "
                                 f"(it has {', '.join(map(str, doc))}; the planner reads {', '.join(NODE_SECTIONS)})")
            merged: dict = {}
            for key in sections:
                params = doc[key]["ros__parameters"]
                if not isinstance(params, dict):
                    raise ValueError(f"{path}: {key}.ros__parameters must be a mapping of parameters")
                merged.update(params)
            doc = merged
        if not isinstance(doc, dict):
            raise ValueError(f"{path}: a mapping of planner parameters expected (or a ROS 2 parameters file)")
        known = {f.name for f in dataclasses.fields(PlannerConfig)}
        unknown = sorted(set(map(str, doc)) - known)
        problems = [f"unknown planner parameter(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})"] \
            if unknown else []
        for key in sorted(set(map(str, doc)) & known):  # each value checked alone: every bad one named at once
            try:
                PlannerConfig(**{key: doc[key]})
            except (TypeError, ValueError) as exc:
                problems.append(str(exc))
        if problems:
            raise ValueError(f"{path}: " + "; ".join(problems))
        values = dict(doc)
    if solo_workers is not None:
        values["solo_workers"] = solo_workers
    try:
        return PlannerConfig(**values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None


def _map_inputs(scenario) -> tuple:
    """The (what, path) of the map YAML and image the scenario reads (none without a map): an output there would
    overwrite them."""
    if scenario.map_file is None:
        return ()
    from mrnav_sim.model.occupancy_map import map_files

    yaml_file, image = map_files(scenario.map_file)
    return (("scenario's map", str(yaml_file)), ("scenario's map image", str(image)))


def _written(path: str, write, whole: bool = True) -> bool:
    """``write(target)`` of the output ``path``: True when done; else False, the error said on stderr (a full disk,
    a folder gone). With ``whole`` the target is a temporary file renamed onto ``path`` when complete, so that no
    truncated output is left (:func:`mrnav_sim.launch.whole_file.written_whole`); without, ``write`` sees to it."""
    try:
        if whole:
            with written_whole(path) as tmp:
                write(tmp)
        else:
            write(path)
    except OSError as exc:
        print(f"error: cannot write {path}: {exc.strerror or exc}", file=sys.stderr)
        return False
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mrnav_planner.plan",
                                     description="Plan every robot of a scenario with QOPSO.")
    add_scenario_args(parser, "scenario YAML file")
    parser.add_argument("--out", default=None,
                        help="output JSON file (may be left out when --plot or --fleet-plot is given: a figure only)")
    parser.add_argument("--seed", type=_seed, default=0, help="random seed of PSO, >= 0 (default 0)")
    parser.add_argument("--plot", default=None, help="write Fig. 7a/7b style figure (PNG) here")
    parser.add_argument("--fleet-plot", default=None,
                        help="write the fleet figure here: paths with waits, space-time view, separation over time")
    parser.add_argument("--solo-workers", type=_seed, default=None, metavar="N",  # an integer >= 0, like a seed
                        help="worker processes (forked) for the robots' solo paths of fleets of 16 robots or more; "
                             "0: one per CPU, 1: this process; the plan is the same for any N (default: the "
                             "--params file's solo_workers, else 0)")
    parser.add_argument("--params", default=None, metavar="FILE",
                        help="planner parameters (e.g. config/planner.yaml: smoothing, coordination, the search's "
                             "counts); the rest keep their defaults")
    args = parser.parse_args(argv)
    resolve_scenario(parser, args)
    if args.out is None and not (args.plot or args.fleet_plot):
        parser.error("nothing to write: give --out FILE.json (the plan), --plot or --fleet-plot (a figure)")
    try:
        config = planner_config(args.params, args.solo_workers)
    except ValueError as exc:
        parser.error(f"--params: {exc}")
    try:  # the scenario first: a refused command creates no output folder
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    if args.out is not None and Path(args.out).suffix.lower() in FIGURE_SUFFIXES:  # a figure name there is a slip
        parser.error(f"--out {args.out}: the plan is written as JSON; a figure goes to --plot or --fleet-plot")
    try:
        made = check_output_files((("--out", args.out, ()), ("--plot", args.plot, FIGURE_SUFFIXES),
                                   ("--fleet-plot", args.fleet_plot, FIGURE_SUFFIXES)),
                                  inputs=(("--scenario", args.scenario), ("--params", args.params),
                                          *_map_inputs(scenario)))
    except OutputError as exc:
        parser.error(str(exc))
    try:
        result = plan(scenario, seed=args.seed, config=config,
                      progress=lambda text: print(f"plan: {text}", flush=True))
    except PlanningError as exc:
        print(f"error: {exc.headline()}", file=sys.stderr)
        figures = [f for f in (args.plot, args.fleet_plot) if f]
        if figures:  # no plan to draw: the figures asked for show where and between whom it failed
            from mrnav_sim.launch.plan_failure import plot_plan_failure

            report = exc.report()
            drawn = [f for f in figures if _written(f, lambda tmp: plot_plan_failure(scenario, report, tmp))]
            if drawn:
                print(f"wrote {', '.join(drawn)} (where the plan failed)")
        remove_new_folders(made)  # no plan written: no empty folder left behind either
        if args.out is not None and Path(args.out).exists():  # (a script reading it would take it for this plan)
            print(f"note: {args.out} is an earlier file, left as it was: no plan was written", file=sys.stderr)
        return EXIT_NO_PATH
    if args.out is not None and not _written(args.out, lambda tmp: write_plan(result, tmp), whole=False):
        return EXIT_INVALID
    for r in result.robots:
        shown = shown_notes(r.notes)  # (the PSO's corner fallback stays in the JSON only)
        extra = f"; {'; '.join(shown)}" if shown else ""
        print(f"{r.name}: {r.length_m:.3f} m, {len(r.reference.t)} samples, start delay {r.start_delay_s:.1f} s, "
              f"{r.iterations} PSO iterations, {1000 * r.planning_time_s:.0f} ms{extra}")
    # (each robot's planning time is its solo path's plus an equal share of the fleet's coordination: they add up)
    print(f"fleet: planned makespan {result.makespan_s:.1f} s (last planned arrival), sum of arrivals "
          f"{result.sum_of_costs_s:.1f} s, {len(result.robots)} robot(s), planned in {result.planning_time_s:.2f} s")
    for note in result.notes:
        print(f"note: {note}")
    wrote = [args.out] if args.out is not None else []
    if args.plot:
        from mrnav_planner.figures.plot import plot_plan

        if not _written(args.plot, lambda tmp: plot_plan(scenario, result, tmp)):
            return EXIT_INVALID
        wrote.append(args.plot)
    if args.fleet_plot:
        from mrnav_planner.figures.fleet_plot import plot_fleet

        if not _written(args.fleet_plot, lambda tmp: plot_fleet(scenario, result, tmp)):
            return EXIT_INVALID
        wrote.append(args.fleet_plot)
    print(f"wrote {', '.join(wrote)}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
