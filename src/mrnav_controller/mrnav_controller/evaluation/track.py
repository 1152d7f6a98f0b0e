"""``python -m mrnav_controller.track``: track one reference CSV closed loop and write the result JSON.

Usage::

    python -m mrnav_controller.track --reference REF.csv --out result.json [--model FILE] [--robot FILE]
        [--controller mernn|kanayama|feedforward] [--initial-offset DX DY DYAW]
        [--wheel-noise FRACTION] [--seed N] [--disturbances FILE] [--no-predictor] [--plot FIG.png]

REF.csv has the header ``t,x,y`` (s, m, m) or ``t,x,y,yaw`` (and rad: the
reference's own headings, e.g. a plan's, whose turns in place are then tracked as
turns by the in-place rotation law, as in the graph) and a uniform sample time, taken
from ``t``. The simulation protocol is that of
:mod:`mrnav_controller.evaluation.tracking` with the paper's robot (wheel base 0.2 m,
1 m/s), or with ``--robot FILE`` the robot of that YAML file's ``robot:`` section (a scenario's or a training
config's). result.json holds ``steps``, ``max_abs_error_x_m``,
``max_abs_error_y_m``, ``max_abs_error_yaw_rad`` (map frame, reference minus
robot, over all samples), ``rms_error_position_m``,
``final_position_error_m``, ``max_abs_wheel_speed_mps``,
``saturated_steps`` and, with ``--initial-offset``,
``max_position_error_after_5s_m``.

``--disturbances FILE`` (a YAML file holding a scenario's ``disturbances:``
section, :mod:`mrnav_sim.sim.disturbances`; ``config/disturbances/realistic.yaml``
is the benchmarks' realistic profile) drives the robot through the
simulator's disturbance core; the errors above are then against the true
pose, and the result adds ``max_position_error_m``,
``estimate_max_abs_error_x_m``, ``estimate_max_abs_error_y_m``,
``estimate_max_abs_error_yaw_rad`` (against the odometry estimate the
controller saw), ``max_odom_drift_m``, ``max_odom_drift_yaw_rad`` and
``disturbances`` (the section used) and ``actuator_predictor`` (true when the
MERNN saw the robot through the actuator predictor of the section's lag and
latency, :mod:`mrnav_controller.control.predictor`, as it was trained;
``--no-predictor`` turns it off; Kanayama and feedforward never use it).

A reference that needs wheel speeds above the robot's limit (1 m/s) to be
followed exactly is reported on stderr (first sample, speed needed); one whose
centre speed alone exceeds the limit (a jump no turn can make possible) is
refused with exit status 2.

Exit status: 0 success; 2 bad arguments, an unwritable ``--out`` or ``--plot``,
a missing / malformed reference CSV or an unreachable reference; 3 a model that
cannot be used (missing, corrupt, other robot or sample
time). The reason is printed on stderr.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from mrnav_sim.launch.whole_file import write_text_whole, written_whole
from mrnav_sim.model.goal_point import FULL_TURN_SLACK
from mrnav_sim.sim.disturbances import load_disturbances
from mrnav_sim.model.kinematics import RobotParams, reference_wheel_speeds
from mrnav_sim.model.scenario import read_robot
from mrnav_sim.model.turn_errors import initial_turn_yaw
from mrnav_sim.launch.output_dir import FIGURE_SUFFIXES, OutputError, check_output_files

from mrnav_controller.control.controllers import CONTROLLERS, PredictiveController, make_controller, with_actuator_model
from mrnav_controller.network.model_file import ModelError
from mrnav_controller.evaluation.reference_csv import ReferenceError, read_reference
from mrnav_controller.evaluation.tracking import metrics, simulate


def reference_speed_problem(xy: np.ndarray, dt: float, params: RobotParams,
                            yaw: np.ndarray | None = None) -> tuple[str, str] | None:
    """``("error", why)`` when the reference's centre speed exceeds the wheel limit somewhere (no wheel speeds
    can follow it), ``("warning", why)`` when only the wheel speeds of exact inverse kinematics do (a turn
    too tight for the speed), else None. ``xy``: (K, 2) [m] every ``dt`` [s]; ``yaw`` (K,) [rad] or None: the
    reference's own headings (its turns in place)."""
    if len(xy) < 2:
        return None
    limit = params.max_wheel_speed
    with np.errstate(over="ignore", invalid="ignore"):  # (a 1e308 coordinate: inf, refused below in words)
        centre = np.hypot(*np.diff(xy, axis=0).T) / dt
    k = int(np.argmax(centre))
    if centre[k] > limit + 1e-9:
        return "error", (f"the reference moves {centre[k] * dt:.3f} m in one step at t = {k * dt:.2f} s, "
                         f"{centre[k]:.2f} m/s, above the wheel-speed limit of {limit:g} m/s: no robot can follow it")
    if yaw is None:
        _, wheels = reference_wheel_speeds(xy, dt, params)
    else:
        yaw = np.unwrap(yaw)
        _, wheels = reference_wheel_speeds(xy, dt, params, initial_yaw=initial_turn_yaw(xy, yaw), turn_yaw=yaw)
    peak = np.max(np.abs(wheels), axis=1)
    k = int(np.argmax(peak))
    if peak[k] > limit + 1e-9:
        return "warning", (f"following it exactly needs {peak[k]:.2f} m/s on a wheel at t = {k * dt:.2f} s, above "
                           f"the limit of {limit:g} m/s; the commands will be saturated")
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrnav_controller.track",
                                 description="Track a reference CSV (t,x,y or t,x,y,yaw) with the kinematic robot model.")
    ap.add_argument("--reference", required=True,
                    help="reference CSV with header t,x,y [s, m, m] or t,x,y,yaw [.., rad] (turns in place kept)")
    ap.add_argument("--out", required=True, help="result JSON to write")
    ap.add_argument("--model", default=None, help="MERNN model file (default: the shipped model)")
    ap.add_argument("--robot", default=None, metavar="FILE",
                    help="drive the robot of this YAML file's 'robot:' section (a scenario or a training config; "
                         "default: the paper's robot, wheel base 0.2 m, 1 m/s)")
    ap.add_argument("--controller", default="mernn", choices=CONTROLLERS)
    ap.add_argument("--initial-offset", nargs=3, type=float, metavar=("DX", "DY", "DYAW"), default=None,
                    help="start pose offset from the first reference pose [m, m, rad]")
    ap.add_argument("--wheel-noise", type=float, default=0.0, metavar="FRACTION",
                    help="multiplicative Gaussian wheel-speed noise, e.g. 0.05 for 5 %%")
    ap.add_argument("--seed", type=int, default=None,
                    help="seed of --wheel-noise (default 0; a --disturbances profile uses its own seed)")
    ap.add_argument("--disturbances", default=None, metavar="FILE",
                    help="YAML file with a 'disturbances:' section (wheel slip, lag, latency, drops, odometry drift)")
    ap.add_argument("--plot", default=None, metavar="FIG.png", help="write the tracking figure")
    ap.add_argument("--no-predictor", action="store_true",
                    help="MERNN: do not compensate the disturbances' actuator lag and latency with the actuator "
                         "predictor (the shipped model is trained behind it)")
    args = ap.parse_args(argv)
    if not math.isfinite(args.wheel_noise) or args.wheel_noise < 0:
        print(f"error: --wheel-noise must be a finite fraction >= 0, got {args.wheel_noise}", file=sys.stderr)
        return 2
    if args.wheel_noise > 1.0:
        print(f"error: --wheel-noise {args.wheel_noise:g} is a fraction: {100 * args.wheel_noise:g} % of the wheel "
              f"speed (percent given for a fraction? 5 % is 0.05)", file=sys.stderr)
        return 2
    if args.seed is not None and args.seed < 0:
        print(f"error: --seed must be >= 0, got {args.seed}", file=sys.stderr)
        return 2
    if args.seed is not None and args.disturbances is not None:
        print("warning: --seed is --wheel-noise's; the --disturbances profile draws from its own seed",
              file=sys.stderr)
    seed = 0 if args.seed is None else args.seed
    if args.initial_offset is not None and not all(math.isfinite(v) for v in args.initial_offset):
        print("error: --initial-offset values must be finite", file=sys.stderr)
        return 2
    if args.initial_offset is not None and abs(args.initial_offset[2]) > 2.0 * math.pi + FULL_TURN_SLACK:
        print(f"error: --initial-offset DYAW {args.initial_offset[2]:g} rad is beyond a full turn (degrees given for "
              f"radians?)", file=sys.stderr)
        return 2
    disturbances = None
    if args.disturbances is not None:
        if args.wheel_noise > 0:
            print("error: --wheel-noise and --disturbances exclude each other (use the section's wheel_noise)",
                  file=sys.stderr)
            return 2
        try:
            disturbances = load_disturbances(args.disturbances)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    try:  # every input first: a refused command creates no output folder
        xy, dt, yaw = read_reference(args.reference)
    except ReferenceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    params = RobotParams()
    if args.robot is not None:
        try:
            params = read_robot(args.robot)
        except ValueError as exc:
            print(f"error: --robot {exc}", file=sys.stderr)
            return 2
    problem = reference_speed_problem(xy, dt, params, yaw)
    if problem:
        severity, text = problem
        print(f"{severity}: {args.reference}: {text}", file=sys.stderr)
        if severity == "error":
            return 2
    if args.model is not None and args.controller != "mernn":
        print(f"warning: --model is the MERNN's: not used with --controller {args.controller}", file=sys.stderr)
    try:
        controller = make_controller(args.controller, params, model_path=args.model, sample_time=dt)
    except ModelError as exc:
        if any(p.startswith("trained for sample_time") for p in exc.problems):  # the reference's T, not a robot's
            print(f"error: {args.reference} is sampled every {dt:g} s, but MERNN model {exc.source} was "
                  f"{next(p for p in exc.problems if p.startswith('trained for sample_time')).split(' but ')[0]} s "
                  f"(re-sample the reference, train a model for it, or use --controller kanayama)", file=sys.stderr)
        elif any(p.startswith("trained for") for p in exc.problems):  # another robot than track's
            driven = f"the robot of {args.robot}" if args.robot else "the paper's robot"
            print(f"error: {exc} (track drives {driven}: wheel base {params.wheel_base:g} m, wheel speeds "
                  f"up to {params.max_wheel_speed:g} m/s; a model of another robot runs with --robot FILE, a scenario "
                  f"or training config of that robot)", file=sys.stderr)
        else:
            print(f"error: {exc}", file=sys.stderr)
        return 3
    if args.controller == "mernn" and not args.no_predictor:
        controller = with_actuator_model(controller, params, dt, disturbances)
    if Path(args.out).suffix.lower() in FIGURE_SUFFIXES:  # (a figure name there is a slip, as for plan)
        print(f"error: --out {args.out}: the result is written as JSON; a figure goes to --plot", file=sys.stderr)
        return 2
    try:
        check_output_files((("--out", args.out, ()), ("--plot", args.plot, FIGURE_SUFFIXES)),
                           inputs=(("--reference", args.reference), ("--model", args.model),
                                   ("--disturbances", args.disturbances)))
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    offset = tuple(args.initial_offset) if args.initial_offset is not None else (0.0, 0.0, 0.0)
    run = simulate(xy, dt, params, controller, initial_offset=offset, wheel_noise=args.wheel_noise,
                   seed=seed, disturbances=disturbances, turn_yaw=yaw)
    result = metrics(run, with_offset=args.initial_offset is not None)
    if disturbances is not None:
        result["disturbances"] = disturbances.as_dict()
        result["actuator_predictor"] = isinstance(controller, PredictiveController)
    result = _null_for_nan(result)  # (strict JSON: e.g. the error after 5 s of a shorter reference is null)
    out = Path(args.out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_text_whole(out, json.dumps(result, indent=2, allow_nan=False) + "\n")
    except OSError as exc:
        print(f"error: cannot write {out}: {exc}", file=sys.stderr)
        return 2
    if args.plot:
        from mrnav_controller.plot import plot_tracking

        try:
            with written_whole(args.plot) as tmp:
                plot_tracking(run, tmp, title=f"{args.controller} on {Path(args.reference).name}")
        except OSError as exc:
            print(f"error: cannot write {args.plot}: {exc}", file=sys.stderr)
            return 2
    print(json.dumps(result, allow_nan=False))
    return 0


def _null_for_nan(value):
    """``value`` (a result's JSON tree) with every NaN or infinite float as None (null)."""
    if isinstance(value, dict):
        return {k: _null_for_nan(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_null_for_nan(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


if __name__ == "__main__":
    sys.exit(main())
