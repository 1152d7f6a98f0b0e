"""``python -m mrnav_sim.report RUN_DIR_OR_BAG [--out DIR]``: re-make a run's results from its rosbag2 alone.

Reads the bag that ``bringup`` wrote (``RUN_DIR/bag/``, or the bag folder itself) with the
``rosbags`` reader, decoding every message from the definitions stored in the bag, and writes
into ``--out`` (default ``RUN_DIR/report/``, or ``<bag folder>-report/`` beside a bag folder given alone; an
earlier report's files there are replaced, and nothing else in the folder is touched): ``metrics.json`` (computed from the bag's messages
exactly as the launcher computes it from what it received, so the two agree), ``<robot>.csv``
and the figures (``--no-plots`` skips them). Old runs can be re-plotted this way, or a bag
copied from another machine.

``--recover`` first makes a bag that was never closed (a launcher killed by SIGKILL or the OOM killer) whole again,
from the records written before the kill and the run folder's ``scenario.yaml`` and ``plan.json``
(:mod:`mrnav_sim.record.bag_recover`; the original stays in ``RUN_DIR/bag.unclosed/``).

Exit codes: 0 done; 2 no bag / not an mrnav bag / unwritable output / an output folder holding the bag or a run
(it is never cleared: only an earlier report there is replaced).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional

from mrnav_sim.record.bag_run import BagRunError, find_bag, read_run, run_metrics, scored_scenario
from mrnav_sim.launch.output_dir import OutputError, clear_report, writable_dir


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m mrnav_sim.report", description=__doc__.split("\n\n")[0])
    p.add_argument("source", type=Path, help="a run folder of bringup (with bag/) or a bag folder")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default: RUN_DIR/report/; for a bag folder given alone, BAG-report/ beside "
                        "it); an earlier report's files there are replaced, nothing else is touched")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--recover", action="store_true",
                   help="first recover RUN_DIR's bag that was never closed (the launcher was killed): its messages up "
                        "to the kill go into a new RUN_DIR/bag/, the original is kept as RUN_DIR/bag.unclosed/")
    return p.parse_args(argv)


RUN_ONLY = ("bag", "logs", "plan.json", "nodes.json")
"""What a run of ``bringup`` holds and a report does not write: a folder holding one is never cleared for a report."""


def default_out(bag: Path) -> Path:
    """Where a report of ``bag`` goes by default: ``RUN_DIR/report/`` for a run's ``RUN_DIR/bag/``, else a folder
    beside the bag folder, ``<bag folder>-report/`` (not inside it, among the bag's files)."""
    return bag.parent / "report" if bag.name == "bag" else bag.parent / f"{bag.name}-report"


def _check_out(out: Path, bag: Path) -> None:
    """Refuse an ``out`` folder whose clearing would delete the ``bag`` read or another run (OutputError)."""
    o, b = out.resolve(), bag.resolve()
    if o == b or o in b.parents:
        raise OutputError(f"--out {out} holds the bag it reads ({bag}): it would be deleted; give another folder "
                          f"(the default is RUN_DIR/report/)")
    held = [name for name in RUN_ONLY if (out / name).exists()]
    if held:
        raise OutputError(f"--out {out} holds a run of bringup ({', '.join(held)}), which a report never replaces; "
                          f"give another folder (the default is RUN_DIR/report/)")


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    if args.recover:
        from mrnav_sim.record.bag_recover import RecoverError, recover_run_bag

        run_dir = args.source.parent if args.source.name == "bag" else args.source
        try:
            done = recover_run_bag(run_dir)
        except (RecoverError, OSError) as exc:
            print(f"report: --recover: {exc}", file=sys.stderr)
            return 2
        print(f"report: recovered {done.messages} messages on {done.topics} topics from {done.used_bytes} of the "
              f"{done.total_bytes} bytes of the bag never closed ({done.stop or 'every record complete'}); the "
              f"original is in {done.unclosed}/", flush=True)
    try:
        bag = find_bag(args.source)
        out = args.out or default_out(bag)
        _check_out(out, bag)
        made = not out.exists()
        writable_dir(out, what="--out")
        print(f"report: reading {bag}", flush=True)
        try:
            run = read_run(bag)
        except BagRunError:
            if made:
                out.rmdir()  # (empty: nothing was written)
            raise
    except (BagRunError, OutputError) as exc:
        print(f"report: {exc}", file=sys.stderr)
        return 2
    clear_report(out)  # an earlier report there is replaced; nothing else in the folder is touched
    metrics = run_metrics(run)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    for log in run.logs:
        log.write_csv(out / f"{log.name}.csv")
    written = ["metrics.json", *(f"{log.name}.csv" for log in run.logs)]
    if not args.no_plots and any(len(log.t) for log in run.logs):
        from mrnav_sim.launch.report_plots import write_figures

        written += [p.name for p in write_figures(run.scenario, run.logs, run.plan_report, out,
                                                   scored_scenario(run.scenario, run.run))]
    total = sum(run.counts.values())
    n = len(run.logs)
    print(f"report: {total} messages on {len(run.counts)} topics; scenario '{run.scenario.name}', "
          f"{n} robot{'s' if n != 1 else ''}, {metrics['sim_time_s']:.1f} s simulated, all reached: "
          f"{'yes' if metrics['all_reached'] else 'no'}, collisions {len(metrics['collisions'])}")
    print(f"report: wrote {', '.join(written)} in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
