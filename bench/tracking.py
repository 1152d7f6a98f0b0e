"""Benchmark of the tracking controllers on the paper's reference paths (Eqs. 14 to 18), side by side.

    .venv/bin/python bench/tracking.py [--out bench_tracking.md] [--paper-model FILE] [--clean-model FILE]
        [--random N] [--no-disturbances] [--no-oracle]

Rows: each reference x {MERNN default (shipped model, trained with domain
randomisation), MERNN clean-trained (same data without disturbances), MERNN with the paper's
input layout, kanayama, feedforward} x {clean, initial offset (0.1 m, -0.1 m,
0.2 rad), 5 % wheel-speed noise (seed 1)}. Columns: max |ex|, max |ey| [cm]
(map frame, reference minus robot), max |e_theta| [rad], RMS position error
[cm], max wheel speed [m/s], position error after 5 s [cm] (offset rows),
and the paper's own numbers (Tables 4, 5, 6). Then the same statistics on
unseen random smooth references (a seed stream never used in training) and
the per-step inference time.

Disturbance table (``--no-disturbances`` skips it): every disturbance alone
and the combined realistic profile (``config/disturbances/realistic.yaml``),
through the simulator's disturbance core (:mod:`mrnav_sim.sim.disturbances`),
on Eqs. 14 to 18, the stop-and-go reference of the fleet crossing (a mid-path
wait from velocity tuning) and the unseen references, for both MERNN models,
Kanayama, Kanayama behind the same actuator predictor, and feedforward: max
and RMS position error against the true pose [cm], max heading error [rad],
max wheel command [m/s]. The MERNN models run behind the actuator predictor
of the profile's lag and latency (:mod:`mrnav_controller.control.predictor`, as the
shipped model is trained and as ``track`` and the node run it); the peer
``kanayama`` row is Kanayama et al.'s law as published (no predictor). The realistic goals are
checked on all samples and, separately, after the first second (the start
transient: the paper's references start at full speed from a robot at rest,
so with one step of latency the robot cannot move during the first step
while the reference moves by ``v T``: the strict start floor, printed per
reference).

Floor audit (``--no-oracle`` skips it, about half of the run): on the
realistic profile and its very draws, the oracles of
:mod:`mrnav_controller.evaluation.oracle` (receding-horizon optimal control
with the simulator's exact robot model, solved with scipy): *informed* (true
pose, wheels, lag, latency, slip bias known; future noise and drops, and drops
of the commands in flight, not: a causal controller), *clairvoyant* (future draws known too: its errors bound from
above the strict floor of any causal controller on that realisation), and the
informed oracle weighted on heading alone or on position alone. A claimed
floor the clairvoyant oracle beats is not a floor; the informed oracle's
figures are what perfect reaction achieves against noise nobody can foresee.

Turn-in-place table: the planner's reference of ``config/turn_in_place.yaml``
(robot1 started facing backwards, yaw pi, ending at a goal yaw of pi/2; robot2 started
at right angles, ending turned round), run through the controller node's own logic
(:class:`mrnav_controller.control.session.TrackingSession`: the in-place rotation law during
the turns, the tracking controller elsewhere; the MERNN behind the actuator predictor of the
profile, as the node runs it) for the MERNN default model, Kanayama and
feedforward, clean and under the realistic profile; and, side by side, the same start
with a plan that does not turn first (``turn_threshold`` above pi: the behaviour before the
turns). Columns (:func:`mrnav_controller.evaluation.turn_tracking.turn_metrics`): position
error during the turns, heading error at the end of the turns, largest distance to the path,
largest position error, final heading error to the goal yaw, max wheel command.

References: :mod:`mrnav_controller.evaluation.paper_references` (the coefficients in cm,
x sampled uniformly as the paper does, T = 0.1 s; Eq. 15 tracked as printed).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from mrnav_sim.sim.disturbances import Disturbances, OdomDrift, OdomNoise, load_disturbances
from mrnav_sim.model.kinematics import RobotParams
from mrnav_controller.control.controllers import (FeedforwardController, KanayamaController, MernnController,
                                                  with_actuator_model)
from mrnav_sim.model.kinematics import reference_wheel_speeds
from mrnav_controller.training.dataset import DatasetConfig, random_references
from mrnav_controller.network.model_file import ModelError, default_model_path, load_model
from mrnav_controller.evaluation.paper_references import EQUATIONS, reference
from mrnav_controller.evaluation.oracle import OracleConfig, actuator_draws, simulate_oracle, start_floor
from mrnav_controller.evaluation.tracking import metrics, simulate
from mrnav_controller.evaluation.turn_tracking import simulate_session, turn_metrics
from mrnav_controller.control.session import TrackingSession, validate_plan

T = 0.1
P = RobotParams()
OFFSET = (0.1, -0.1, 0.2)
REPO = Path(__file__).resolve().parents[1]
REALISTIC = load_disturbances(str(REPO / "config/disturbances/realistic.yaml"))
PROFILES = {  # each disturbance alone (the realistic profile's value), then the combination
    "lag 0.1 s": Disturbances(seed=7, actuator_time_constant_s=REALISTIC.actuator_time_constant_s),
    "accel limit 2 m/s^2": Disturbances(seed=7, wheel_accel_limit_mps2=2.0),
    "wheel noise 5 %": Disturbances(seed=7, wheel_noise=REALISTIC.wheel_noise),
    "slip bias +2 / -2 %": Disturbances(seed=7, wheel_slip_bias=REALISTIC.wheel_slip_bias),
    "latency 1 step": Disturbances(seed=7, command_latency_steps=REALISTIC.command_latency_steps),
    "drop 1 %": Disturbances(seed=7, command_drop_probability=REALISTIC.command_drop_probability),
    "odometry drift + noise, fix every 5 s": Disturbances(seed=7, odom_drift=OdomDrift(0.002, 0.001),
                                                          odom_noise=OdomNoise(0.002, 0.002), correction_period_s=5.0),
    "realistic": REALISTIC,
}


def controllers(paper_model_path: Path, clean_model_path: Path):
    out = {"MERNN default": MernnController(load_model(None, P, T))}
    if clean_model_path.is_file():
        out["MERNN clean-trained"] = MernnController(load_model(clean_model_path, P, T))
    else:
        print(f"note: no clean-trained model at {clean_model_path}; that row is skipped", file=sys.stderr)
    if paper_model_path.is_file():
        out["MERNN paper layout"] = MernnController(load_model(paper_model_path, P, T))
    else:
        print(f"note: no paper-layout model at {paper_model_path}; that row is skipped", file=sys.stderr)
    out["kanayama"] = KanayamaController(P)
    out["feedforward"] = FeedforwardController(P)
    return out


def row(m: dict) -> list[str]:
    after = m.get("max_position_error_after_5s_m")
    return [f"{100 * m['max_abs_error_x_m']:.3f}", f"{100 * m['max_abs_error_y_m']:.3f}",
            f"{m['max_abs_error_yaw_rad']:.4f}", f"{100 * m['rms_error_position_m']:.3f}",
            f"{m['max_abs_wheel_speed_mps']:.3f}", "" if after is None else f"{100 * after:.3f}"]


def inference_time(model_ctrl: MernnController, n: int = 20000) -> tuple[float, float]:
    """Median per-step time [us] of the policy step alone and of the whole controller command."""
    policy = model_ctrl.policy
    rng = np.random.default_rng(0)
    feats = rng.normal(0, 0.05, (256, 7))
    inputs = feats[:, :policy.n_inputs]
    best_policy, best_cmd = [], []
    for _ in range(5):
        state = policy.reset()
        t0 = time.perf_counter()
        for i in range(n):
            _, state = policy.step(inputs[i & 255], state)
        best_policy.append((time.perf_counter() - t0) / n)
        pose, ref, speeds, meas = np.zeros(3), np.array([0.01, 0.0, 0.01]), np.array([0.2, 0.21]), np.zeros(2)
        t0 = time.perf_counter()
        for i in range(n):
            model_ctrl.command(pose, ref, speeds, meas)
        best_cmd.append((time.perf_counter() - t0) / n)
    return 1e6 * float(np.median(best_policy)), 1e6 * float(np.median(best_cmd))


TRANSIENT_S = 1.0


PREDICTED = ("MERNN default", "MERNN clean-trained", "kanayama + predictor")
"""Controllers of the disturbance table that run behind the actuator predictor of the profile."""


def stop_and_go_reference() -> np.ndarray:
    """The fleet crossing's reference (K, 2) [m]: along y = 2 then up to (5, 4), waiting mid-path for a robot
    crossing downwards at x = 2.5 (velocity tuning, 0.15 m/s, 0.25 m/s^2; tests/test_fleet_coordination.py)."""
    from mrnav_planner.fleet.velocity_tuning import Stations, levels_for, tune
    from mrnav_planner.path import smoothing

    curve = smoothing.spline_curve(np.array([[0.5, 2.0], [3.0, 2.0], [5.0, 4.0]]))
    t = np.arange(300) * T
    other = np.column_stack([np.full_like(t, 2.5), 4.0 - 0.15 * t])
    return tune(Stations(curve, 0.15, T, levels_for(0.15, T, 0.25)), [other[other[:, 1] >= 0.3]], 0.36, 1500).xy


def heading_noise_floor(xy: np.ndarray, profile: Disturbances) -> float:
    """Largest heading change [rad] (after ``TRANSIENT_S``) the profile's wheel noise alone makes over the last
    ``L + 1`` steps at the reference wheel speeds, with the simulator's own noise draws (seed, stream order).

    Printed as a "floor" before the oracle audit; it is not one: the clairvoyant oracle stays far below it (any
    command sequence, hence a causal controller's, may cancel the noise), and the informed oracle, which cannot
    foresee the noise, ends above it (the lag spreads a correction over several steps)."""
    _, speeds = reference_wheel_speeds(xy, T, P)
    noise = actuator_draws(profile, speeds.shape[0])[1]
    turn = T * profile.wheel_noise * (speeds[:, 1] * noise[:, 1] - speeds[:, 0] * noise[:, 0]) / P.wheel_base
    window = np.convolve(turn, np.ones(profile.command_latency_steps + 1))[:turn.size]
    return float(np.max(np.abs(window[int(round(TRANSIENT_S / T)):])))


def disturbed(xy: np.ndarray, ctrl, profile: Disturbances) -> dict:
    """Errors of one run under ``profile``: all samples, and after the first ``TRANSIENT_S`` seconds."""
    return run_stats(simulate(xy, T, P, ctrl, disturbances=profile))


def run_stats(run) -> dict:
    """Errors of one run (a TrackingRun or an OracleRun): all samples, and after the first ``TRANSIENT_S`` seconds."""
    e = run.errors
    pos = np.hypot(e[:, 0], e[:, 1])
    late = run.t >= TRANSIENT_S - 1e-9
    return {"max": float(np.max(pos)), "rms": float(np.sqrt(np.mean(pos ** 2))), "yaw": float(np.max(np.abs(e[:, 2]))),
            "max_late": float(np.max(pos[late])), "yaw_late": float(np.max(np.abs(e[late, 2]))),
            "wheel": float(np.max(np.abs(run.commands)))}


ORACLE_ROWS = {  # benchmark row: (oracle kind, cost weights); the weighted variants answer one goal each
    "oracle, informed": ("informed", OracleConfig()),
    "oracle, clairvoyant": ("clairvoyant", OracleConfig()),
    "oracle, informed, heading-weighted": ("informed", OracleConfig(position_scale=0.1, yaw_scale=0.01)),
    "oracle, informed, position-weighted": ("informed", OracleConfig(position_scale=0.01, yaw_scale=0.2)),
}
"""The oracles of the floor audit (:mod:`mrnav_controller.evaluation.oracle`), run on the realistic profile."""


def aggregate(ms: list[dict]) -> dict:
    """Worst over references (mean for the RMS) of :func:`run_stats` dicts."""
    return {k: (float(np.mean([m[k] for m in ms])) if k == "rms" else max(m[k] for m in ms)) for k in ms[0]}


def table_row(pname: str, rname: str, cname: str, agg: dict) -> str:
    """One markdown row of the disturbance table."""
    return (f"| {pname} | {rname} | {cname} | {100 * agg['max']:.2f} | {100 * agg['rms']:.2f} | {agg['yaw']:.4f} | "
            f"{100 * agg['max_late']:.2f} | {agg['yaw_late']:.4f} | {agg['wheel']:.3f} |")


def disturbance_tables(ctrls: dict, random_refs: np.ndarray, with_oracle: bool = True) -> list[str]:
    """Markdown lines of the disturbance benchmark and of the realistic-profile goals."""
    names = [c for c in ctrls if c != "MERNN paper layout"]
    names.insert(names.index("kanayama") + 1, "kanayama + predictor")
    ctrls = {**ctrls, "kanayama + predictor": ctrls["kanayama"]}
    refs = {eq: [reference(eq)] for eq in EQUATIONS}
    refs["stop-and-go (fleet crossing)"] = [stop_and_go_reference()]
    refs[f"{len(random_refs)} unseen random"] = list(random_refs)
    lines = ["", "## Disturbances (true-pose errors; each disturbance alone, then the realistic profile)", "",
             "Realistic profile: " + ", ".join(f"{k} {v}" for k, v in REALISTIC.as_dict().items()
                                                if k not in ("odom_drift", "odom_noise") and v not in (0, 0.0)), "",
             "| disturbance | reference | controller | max position error [cm] | RMS [cm] | max abs etheta [rad] | "
             f"max after {TRANSIENT_S:g} s [cm] | etheta after {TRANSIENT_S:g} s [rad] | max wheel [m/s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    results: dict = {}
    for pname, profile in PROFILES.items():
        for rname, xys in refs.items():
            for cname in names:
                ctrl = ctrls[cname]
                if cname in PREDICTED:
                    ctrl = with_actuator_model(ctrl, P, T, profile)
                agg = aggregate([disturbed(xy, ctrl, profile) for xy in xys])
                results[(pname, rname, cname)] = agg
                lines.append(table_row(pname, rname, cname, agg))
            if pname == "realistic" and with_oracle:
                for oname, (kind, cfg) in ORACLE_ROWS.items():
                    agg = aggregate([run_stats(simulate_oracle(xy, T, P, profile, kind, cfg)) for xy in xys])
                    results[(pname, rname, oname)] = agg
                    lines.append(table_row(pname, rname, oname, agg))
            print(f"... disturbance {pname}, {rname}: done", file=sys.stderr, flush=True)
    lines += ["", "## Realistic-profile goals (MERNN default: max position error <= 2 cm, heading <= 0.05 rad, ahead "
              "of Kanayama on every reference, wheels within 1 m/s)", ""]
    for rname, xys in refs.items():
        m, k = results[("realistic", rname, "MERNN default")], results[("realistic", rname, "kanayama")]
        bound = max(start_floor(xy, REALISTIC) for xy in xys)
        lines.append(
            f"- {rname}: all samples {100 * m['max']:.2f} cm / {m['yaw']:.4f} rad: "
            f"{'yes' if m['max'] <= 0.02 and m['yaw'] <= 0.05 else 'NO'} (strict start floor {100 * bound:.2f} cm); "
            f"after {TRANSIENT_S:g} s {100 * m['max_late']:.2f} cm / {m['yaw_late']:.4f} rad: "
            f"{'yes' if m['max_late'] <= 0.02 and m['yaw_late'] <= 0.05 else 'NO'}; ahead of Kanayama "
            f"(Kanayama: max {100 * k['max']:.2f}, after {TRANSIENT_S:g} s {100 * k['max_late']:.2f}, RMS "
            f"{100 * k['rms']:.2f} cm; MERNN RMS {100 * m['rms']:.2f} cm): max {'yes' if m['max'] < k['max'] else 'NO'}, after "
            f"{TRANSIENT_S:g} s {'yes' if m['max_late'] < k['max_late'] else 'NO'}, RMS "
            f"{'yes' if m['rms'] < k['rms'] else 'NO'}; wheels <= 1 m/s: {'yes' if m['wheel'] <= 1.0 else 'NO'}")
    if with_oracle:
        lines += floor_audit(refs, results)
    return lines


def floor_audit(refs: dict, results: dict) -> list[str]:
    """Markdown lines of the floor audit: each claimed floor against the oracles of the realistic profile."""
    lines = ["", "## Floor audit (realistic profile, the simulator's draws; oracles of "
             "mrnav_controller.evaluation.oracle)", "",
             "Start floor: with L steps of latency the robot at rest cannot move before step L, so the error at "
             "sample L is the reference's travel |xy(L) - xy(0)| for any controller (strict). Heading noise kick: "
             "the old heading 'floor' (the wheel noise's turn over the last L + 1 steps at the reference speeds). "
             "Informed oracle: true pose, wheels, lag, latency and slip bias known; future noise and drops (and "
             "drops of the commands in flight) unknown: a causal controller, its figures achieved, not bounds; "
             "clairvoyant: the run's draws known too (its errors bound the strict floor of any causal controller "
             "from above). Heading- / position-weighted: the informed oracle's cost on one goal. Reachable: by the "
             "better informed oracle of the two.", "",
             "| reference | start floor [cm] | MERNN max [cm] | noise kick [rad] | clairvoyant etheta [rad] | "
             "informed etheta [rad] | heading-weighted etheta [rad] | MERNN etheta [rad] | informed after 1 s [cm] | "
             "position-weighted after 1 s [cm] | MERNN after 1 s [cm] | heading goal reachable without foresight | "
             "2 cm after 1 s reachable |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for rname, xys in refs.items():
        m = results[("realistic", rname, "MERNN default")]
        inf = results[("realistic", rname, "oracle, informed")]
        cla = results[("realistic", rname, "oracle, clairvoyant")]
        hw = results[("realistic", rname, "oracle, informed, heading-weighted")]
        pw = results[("realistic", rname, "oracle, informed, position-weighted")]
        start = max(start_floor(xy, REALISTIC) for xy in xys)
        kick = max(heading_noise_floor(xy, REALISTIC) for xy in xys)
        best_yaw, best_late = min(inf["yaw"], hw["yaw"]), min(inf["max_late"], pw["max_late"])
        lines.append(f"| {rname} | {100 * start:.2f} | {100 * m['max']:.2f} | {kick:.4f} | {cla['yaw']:.4f} | "
                     f"{inf['yaw']:.4f} | {hw['yaw']:.4f} | {m['yaw']:.4f} | {100 * inf['max_late']:.2f} | "
                     f"{100 * pw['max_late']:.2f} | {100 * m['max_late']:.2f} | "
                     f"{'yes' if best_yaw <= 0.05 else 'NO'} ({best_yaw:.4f}) | "
                     f"{'yes' if best_late <= 0.02 else 'NO'} ({100 * best_late:.2f}) |")
    return lines


def _cm(x) -> str:
    return "-" if x is None else f"{100 * x:.2f}"


def _rad(x) -> str:
    return "-" if x is None else f"{abs(x):.4f}"


def turn_table(ctrls: dict, plot: str | None = None) -> list[str]:
    """Markdown lines of the turn-in-place benchmark (module docstring); ``plot``: also draw robot1's MERNN runs."""
    from mrnav_sim.model.scenario import load_scenario
    from mrnav_planner.config import PlannerConfig
    from mrnav_planner.planner import plan

    scn = load_scenario(REPO / "config/turn_in_place.yaml")
    plans = {"turns in place": plan(scn, seed=0),
             "no start turn (before)": plan(dataclasses.replace(scn, robots=tuple(
                 dataclasses.replace(r, goal_yaw=None) for r in scn.robots)), seed=0,
                 config=PlannerConfig(turn_threshold=4.0))}
    lines = ["", "## Turns in place (config/turn_in_place.yaml, the controller node's logic: rotation law during turns)",
             "", "| plan | robot (start yaw -> goal yaw) | controller | disturbances | reached | position error during "
             "turns [cm] | heading error at turn ends [rad] | max distance to the path [cm] | max position error [cm] | "
             "final heading error [rad] | max wheel [m/s] |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    drawn: dict = {}
    for pname, result in plans.items():
        for task, r in zip(scn.robots, result.robots):
            ref = r.reference
            p = validate_plan("map", "map", ref.t, ref.xy, ref.yaw)
            goal = "path end" if pname.startswith("no") or task.goal_yaw is None else f"{task.goal_yaw:.2f}"
            for cname in ("MERNN default", "kanayama", "feedforward"):
                for dname, profile in (("none", None), ("realistic", REALISTIC)):
                    ctrl = ctrls[cname]
                    if cname in PREDICTED:       # as the controller node runs it (actuator_predictor)
                        ctrl = with_actuator_model(ctrl, P, T, profile)
                    session = TrackingSession(P, T, ctrl)
                    run = simulate_session(session, p, np.array([*task.start, task.start_yaw]), P, T, profile)
                    m = turn_metrics(run)
                    if task.name == "robot1" and cname == "MERNN default" and profile is None:
                        drawn[pname] = run
                    lines.append(f"| {pname} | {task.name} ({task.start_yaw:.2f} -> {goal}) | {cname} | {dname} | "
                                 f"{'yes' if m['reached'] else 'NO'} | {_cm(m['max_turn_position_error_m'])} | "
                                 f"{_rad(m['max_turn_end_yaw_error_rad'])} | {_cm(m['max_path_deviation_m'])} | "
                                 f"{_cm(m['max_position_error_m'])} | {_rad(m['final_yaw_error_rad'])} | "
                                 f"{m['max_abs_wheel_speed_mps']:.3f} |")
    if plot:
        from mrnav_controller.plot import plot_turns

        plot_turns(drawn, Path(plot), "robot1 of config/turn_in_place.yaml started facing backwards, MERNN "
                                      "(+ rotation law), no disturbances")
        lines += ["", f"Figure: {plot}"]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="also write the tables (markdown) to this file")
    ap.add_argument("--paper-model", default=str(default_model_path().with_name("mernn_paper_layout.json")),
                    help="the MERNN with the paper's layout (default: the shipped mernn_paper_layout.json)")
    ap.add_argument("--clean-model", default=str(default_model_path().with_name("mernn_clean.json")),
                    help="the MERNN trained without domain randomisation (default: the shipped mernn_clean.json)")
    ap.add_argument("--random", type=int, default=50, help="number of unseen random references")
    ap.add_argument("--no-disturbances", action="store_true", help="skip the disturbance table")
    ap.add_argument("--no-oracle", action="store_true",
                    help="skip the oracles of the floor audit (about 8 min of the run under load)")
    ap.add_argument("--turns-only", action="store_true", help="only the turn-in-place table")
    ap.add_argument("--turn-plot", default=None, help="draw the turn-in-place runs of robot1 to this PNG")
    args = ap.parse_args(argv)
    from bench_args import at_least, refused, writable_file

    if refused([at_least("--random", args.random, 1), writable_file("--out", args.out),
                writable_file("--turn-plot", args.turn_plot)]
               + [None if Path(m).is_file() else f"{opt}: no model file {m}"
                  for opt, m in (("--paper-model", args.paper_model), ("--clean-model", args.clean_model))]):
        return 2
    try:
        ctrls = controllers(Path(args.paper_model), Path(args.clean_model))
    except ModelError as exc:  # (another robot's model, a corrupt or foreign file: refused before any work)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.turns_only:
        text = "\n".join(turn_table(ctrls, args.turn_plot)) + "\n"
        print(text)
        if args.out:
            Path(args.out).write_text(text, encoding="utf-8")
        return 0
    lines = ["| reference | controller | case | max abs ex [cm] | max abs ey [cm] | max abs etheta [rad] | "
             "RMS [cm] | max wheel [m/s] | after 5 s [cm] | paper's numbers (x / y / theta) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    goals = []
    paper_refs = {eq: (reference(eq), EQUATIONS[eq][4]) for eq in EQUATIONS}
    paper_refs["stop-and-go (fleet crossing)"] = (stop_and_go_reference(), "not in the paper")
    for eq, (xy, paper_numbers) in paper_refs.items():
        for cname, ctrl in ctrls.items():
            cases = {"clean": metrics(simulate(xy, T, P, ctrl)),
                     "offset": metrics(simulate(xy, T, P, ctrl, initial_offset=OFFSET), with_offset=True),
                     "5 % noise": metrics(simulate(xy, T, P, ctrl, wheel_noise=0.05, seed=1))}
            for case, m in cases.items():
                lines.append(f"| {eq} | {cname} | {case} | " + " | ".join(row(m)) + f" | {paper_numbers} |")
            if cname == "MERNN default":
                c, o, nz = cases["clean"], cases["offset"], cases["5 % noise"]
                goals.append((eq, max(c["max_abs_error_x_m"], c["max_abs_error_y_m"]) <= 0.005
                              and c["max_abs_error_yaw_rad"] <= 0.01,
                              o["max_position_error_after_5s_m"] < 0.02,
                              max(nz["max_abs_error_x_m"], nz["max_abs_error_y_m"]) < 0.02,
                              max(m["max_abs_wheel_speed_mps"] for m in cases.values()) <= 1.0))
    xy15 = reference("Eq. 15 (MR2)")
    notes = [f"Eq. 15 as printed ends at ({xy15[-1, 0]:.2f}, {xy15[-1, 1]:.2f}) m, not at MR2's goal "
             "(3.72, 4.73) m; it is tracked as printed."]

    rng = np.random.default_rng(987654321)   # never a training seed stream
    refs = random_references(rng, DatasetConfig(n_paths=args.random, steps=300), P, T)
    rlines = ["| controller | case | worst max abs ex [cm] | worst max abs ey [cm] | worst max abs etheta [rad] | "
              "mean RMS [cm] | max wheel [m/s] | worst after 5 s [cm] |", "|---|---|---|---|---|---|---|---|"]
    random_ok = None
    for cname, ctrl in ctrls.items():
        for case in ("clean", "offset", "5 % noise"):
            ms = []
            for i, xy in enumerate(refs):
                if case == "clean":
                    ms.append(metrics(simulate(xy, T, P, ctrl)))
                elif case == "offset":
                    ms.append(metrics(simulate(xy, T, P, ctrl, initial_offset=OFFSET), with_offset=True))
                else:
                    ms.append(metrics(simulate(xy, T, P, ctrl, wheel_noise=0.05, seed=100 + i)))
            agg = {k: max(m[k] for m in ms) for k in ("max_abs_error_x_m", "max_abs_error_y_m",
                                                      "max_abs_error_yaw_rad", "max_abs_wheel_speed_mps")}
            agg["rms_error_position_m"] = float(np.mean([m["rms_error_position_m"] for m in ms]))
            if case == "offset":
                agg["max_position_error_after_5s_m"] = max(m["max_position_error_after_5s_m"] for m in ms)
            rlines.append(f"| {cname} | {case} | " + " | ".join(row(agg)) + " |")
            if cname == "MERNN default" and case == "clean":
                random_ok = max(agg["max_abs_error_x_m"], agg["max_abs_error_y_m"]) <= 0.01

    t_policy, t_cmd = inference_time(ctrls["MERNN default"])
    out = ["## Paper references (Eqs. 14 to 18) and the stop-and-go reference of the fleet crossing", "", *lines, "", *notes, "",
           f"## {args.random} unseen random smooth references (30 s each, seed stream 987654321)", "", *rlines, "",
           "## Inference time (this machine, one core)", "",
           f"- MERNN policy step (network only): {t_policy:.1f} us per step",
           f"- MERNN controller command (Eq. 6 errors + features + network + clamp): {t_cmd:.1f} us per step", "",
           "## Goals (MERNN default)", ""]
    for eq, clean, offset, noise, speed in goals:
        out.append(f"- {eq}: clean <= 0.5 cm and <= 0.01 rad: {'yes' if clean else 'NO'}; offset < 2 cm after "
                   f"5 s: {'yes' if offset else 'NO'}; 5 % noise < 2 cm: {'yes' if noise else 'NO'}; wheels <= 1 "
                   f"m/s: {'yes' if speed else 'NO'}")
    out.append(f"- unseen random references <= 1 cm: {'yes' if random_ok else 'NO'}")
    out.append(f"- inference < 50 us per step: {'yes' if t_cmd < 50 else 'NO'}")
    out += turn_table(ctrls, args.turn_plot)
    if not args.no_disturbances:
        out += disturbance_tables(ctrls, refs, not args.no_oracle)
    text = "\n".join(out) + "\n"
    print(text)
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
