"""Command: ``python -m mrnav_planner.plan --scenario FILE --out paths.json [--seed N] [--plot FIG.png]
[--fleet-plot FIG.png]``.

Exit codes: 0 success; 2 invalid scenario (every problem printed); 3 some robot
has no path, or robots cannot get past each other (the message names them, the
place and why). On long work a ``plan: ...`` progress line is printed about once
a second. The JSON layout is in
:mod:`mrnav_planner.report`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mrnav_sim.launch.output_dir import OutputError, check_output_file
from mrnav_sim.model.scenario import ScenarioError, load_scenario

from .config import PlannerConfig
from .planner import PlanningError, plan
from .report import write_plan

EXIT_OK, EXIT_INVALID, EXIT_NO_PATH = 0, 2, 3


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _output_problem(path: str | None, suffixes: tuple[str, ...]) -> str | None:
    """Why ``path`` cannot be written as an output file (None when it can, or when it is not given)."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        return "is a directory; give a file name"
    if not p.parent.exists() and str(p.parent) not in ("", "."):
        return f"folder {p.parent} does not exist"
    if suffixes and p.suffix.lower() not in suffixes:
        return f"unknown figure format {p.suffix or '(none)'!r}; use one of {', '.join(suffixes)}"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mrnav_planner.plan",
                                     description="Plan every robot of a scenario with QOPSO.")
    parser.add_argument("--scenario", required=True, help="scenario YAML file")
    parser.add_argument("--out", required=True, help="output JSON file")
    parser.add_argument("--seed", type=_seed, default=0, help="random seed of PSO, >= 0 (default 0)")
    parser.add_argument("--plot", default=None, help="write Fig. 7a/7b style figure (PNG) here")
    parser.add_argument("--fleet-plot", default=None,
                        help="write the fleet figure here: paths with waits, space-time view, separation over time")
    parser.add_argument("--solo-workers", type=_seed, default=0, metavar="N",  # an integer >= 0, like a seed
                        help="worker processes (forked) for the robots' solo paths of fleets of 16 robots or more; "
                             "0: one per CPU (default), 1: this process; the plan is the same for any N")
    args = parser.parse_args(argv)
    for flag, path, suffixes in (("--out", args.out, ()), ("--plot", args.plot, (".png", ".pdf", ".svg")),
                                 ("--fleet-plot", args.fleet_plot, (".png", ".pdf", ".svg"))):
        problem = _output_problem(path, suffixes)
        if problem:
            parser.error(f"{flag} {path}: {problem}")
        if path is not None:
            try:
                check_output_file(Path(path), flag)
            except OutputError as exc:
                parser.error(str(exc))
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    try:
        result = plan(scenario, seed=args.seed, config=PlannerConfig(solo_workers=args.solo_workers),
                      progress=lambda text: print(f"plan: {text}", flush=True))
    except PlanningError as exc:
        print(f"error: no path for robot {exc.robot}: {exc.reason}", file=sys.stderr)
        return EXIT_NO_PATH
    write_plan(result, args.out)
    for r in result.robots:
        extra = f"; {'; '.join(r.notes)}" if r.notes else ""
        print(f"{r.name}: {r.length_m:.3f} m, {len(r.reference.t)} samples, start delay {r.start_delay_s:.1f} s, "
              f"{r.iterations} PSO iterations, {1000 * r.planning_time_s:.0f} ms{extra}")
    if args.plot:
        from mrnav_planner.figures.plot import plot_plan

        plot_plan(scenario, result, args.plot)
    if args.fleet_plot:
        from mrnav_planner.figures.fleet_plot import plot_fleet

        plot_fleet(scenario, result, args.fleet_plot)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
