"""``python -m mrnav_controller.train --config config/training.yaml --out FILE [--seed N]``.

Generates the training data (:mod:`mrnav_controller.training.dataset`), splits it
half/half into learning and testing sets, trains the MERNN by BPTT
(:mod:`mrnav_controller.training.trainer`), optionally aggregates data from the
network's own rollouts (DAgger), evaluates the result closed loop on unseen
random references, and writes:

- ``FILE``: the model (:mod:`mrnav_controller.network.model_file`);
- ``FILE`` with suffix ``_report.json``: settings, per-epoch history (cost of
  Eq. 13, MSE, accuracy on both sets), held-out tracking errors, timings;
- ``_mse.png`` and ``_accuracy.png``: the paper's Figs. 8 and 9 for this run.

Deterministic for a seed (``--seed`` overrides the config's ``seed``;
``--layout`` overrides ``network.layout``, e.g. ``--layout paper`` for the
paper's input layout; ``--no-randomisation`` sets ``randomisation.fraction`` to 0,
which is how the clean-trained comparison model is made).
Exit status 0 on success, 2 for a bad config or output path.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from mrnav_controller.control.controllers import MernnController
from mrnav_sim.launch.output_dir import OutputError, check_output_files
from mrnav_controller.training.dataset import Dataset, planner_references, random_references, rollout
from mrnav_controller.network.features import feature_scales, layout_columns
from mrnav_controller.network.mernn import init_weights
from mrnav_controller.network.model_file import MernnModel, save_model
from mrnav_controller.training.trainer import split_half, train
from mrnav_controller.evaluation.tracking import metrics, simulate
from mrnav_controller.training.training_config import TrainingSettings, load_settings, settings_digest, settings_document


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _normalise(ds: Dataset, columns, scale, clip, vmax):
    x = np.clip(ds.features[:, :, columns] / scale, -clip, clip)
    return x, ds.targets / vmax


def held_out_evaluation(model: MernnModel, settings: TrainingSettings, rng: np.random.Generator) -> dict:
    """Closed-loop errors of ``model`` on unseen random references (clean, offset, noise) [m, rad]."""
    ev = settings.evaluation
    refs = random_references(rng, settings.dataset, settings.robot, settings.sample_time, ev.paths)
    ctrl = MernnController(model)
    rows = {"clean": [], "offset": [], "noise": []}
    for i, xy in enumerate(refs):
        rows["clean"].append(metrics(simulate(xy, settings.sample_time, settings.robot, ctrl)))
        rows["offset"].append(metrics(simulate(xy, settings.sample_time, settings.robot, ctrl,
                                               initial_offset=tuple(ev.offset)), with_offset=True))
        rows["noise"].append(metrics(simulate(xy, settings.sample_time, settings.robot, ctrl,
                                              wheel_noise=ev.wheel_noise, seed=i)))
    out = {"paths": ev.paths}
    for case, ms in rows.items():
        out[case] = {
            "max_abs_error_x_m": max(m["max_abs_error_x_m"] for m in ms),
            "max_abs_error_y_m": max(m["max_abs_error_y_m"] for m in ms),
            "max_abs_error_yaw_rad": max(m["max_abs_error_yaw_rad"] for m in ms),
            "mean_rms_error_position_m": float(np.mean([m["rms_error_position_m"] for m in ms])),
            "max_abs_wheel_speed_mps": max(m["max_abs_wheel_speed_mps"] for m in ms),
        }
        if case == "offset":
            out[case]["max_position_error_after_5s_m"] = max(m["max_position_error_after_5s_m"] for m in ms)
    return out


def run_training(settings: TrainingSettings, progress=_log) -> tuple[MernnModel, dict]:
    """The whole pipeline; returns the model and the report document."""
    t_start = time.perf_counter()
    seed = settings.seed
    rng_data = np.random.default_rng([seed, 1])
    rng_split = np.random.default_rng([seed, 2])
    rng_init = np.random.default_rng([seed, 3])
    rng_train = np.random.default_rng([seed, 4])
    rng_eval = np.random.default_rng([seed, 5])
    rng_dr = np.random.default_rng([seed, 6])
    net, robot, dt = settings.network, settings.robot, settings.sample_time
    vmax = robot.max_wheel_speed
    columns = layout_columns(net.layout)
    scale = feature_scales(net.layout, vmax, net.error_scale_m, net.error_scale_rad)

    progress(f"generating {settings.dataset.n_paths} random references x {settings.dataset.steps} steps "
             f"and QOPSO references on {settings.dataset.planner_maps} random maps ...")
    refs = random_references(rng_data, settings.dataset, robot, dt)
    qopso, planner_note = planner_references(settings.dataset, robot, dt, seed)
    progress(planner_note)
    if qopso.shape[0]:
        refs = np.concatenate([refs, qopso])
    data = rollout(refs, rng_data, settings.dataset, robot, dt, settings.teacher.gain, settings.teacher.lookahead,
                   randomisation=settings.randomisation, rng_dr=rng_dr)
    learn_idx, test_idx = split_half(refs.shape[0], rng_split)
    learn, test = data.subset(learn_idx), data.subset(test_idx)
    t_data = time.perf_counter() - t_start
    progress(f"data ready in {t_data:.1f} s: {learn.features.shape[0]} learning paths, "
             f"{test.features.shape[0]} testing paths")

    weights = init_weights(len(columns), net.hidden, net.alpha, net.beta, rng_init, net.init_scale)
    history = []
    # (L-BFGS, when configured, is one more record after the last epoch: see trainer.train)
    total_epochs = settings.training.epochs + settings.dagger.rounds * settings.dagger.epochs + \
        (1 if settings.training.lbfgs_iterations > 0 else 0)

    def report(rec):
        history.append(rec)
        if rec.epoch % 10 == 0 or rec.epoch >= total_epochs:
            elapsed = time.perf_counter() - t_start
            progress(f"epoch {rec.epoch:4d}/{total_epochs}  cost(Eq.13) learn {rec.cost_learn:.4f} "
                     f"test {rec.cost_test:.4f} m/s  accuracy learn {rec.accuracy_learn:.3f} % "
                     f"test {rec.accuracy_test:.3f} %  [{elapsed:.0f} s]")

    xl, yl = _normalise(learn, columns, scale, net.input_clip, vmax)
    xt, yt = _normalise(test, columns, scale, net.input_clip, vmax)
    first_cfg = settings.training
    if settings.dagger.rounds > 0:  # polish with L-BFGS only after the last round
        first_cfg = dataclasses.replace(first_cfg, lbfgs_iterations=0)
    result = train(weights, xl, yl, xt, yt, vmax, first_cfg, rng_train, report)
    weights = result.weights
    epoch = history[-1].epoch if history else 0
    for r in range(settings.dagger.rounds):
        progress(f"DAgger round {r + 1}: rolling out the network on {settings.dagger.paths} new references")
        new_refs = random_references(rng_data, settings.dataset, robot, dt, settings.dagger.paths)
        new = rollout(new_refs, rng_data, settings.dataset, robot, dt, settings.teacher.gain,
                      settings.teacher.lookahead, driver=(weights, columns, scale, net.input_clip),
                      randomisation=settings.randomisation, rng_dr=rng_dr)
        nl, nt = split_half(new_refs.shape[0], rng_split)
        learn = Dataset.concat([learn, new.subset(nl)])
        test = Dataset.concat([test, new.subset(nt)])
        xl, yl = _normalise(learn, columns, scale, net.input_clip, vmax)
        xt, yt = _normalise(test, columns, scale, net.input_clip, vmax)
        last = r == settings.dagger.rounds - 1
        cfg = dataclasses.replace(settings.training, epochs=settings.dagger.epochs,
                                  lr=settings.training.lr * settings.dagger.lr_factor,
                                  lbfgs_iterations=settings.training.lbfgs_iterations if last else 0)
        result = train(weights, xl, yl, xt, yt, vmax, cfg, rng_train, report, epoch_offset=epoch)
        weights = result.weights
        epoch = history[-1].epoch
    t_train = time.perf_counter() - t_start - t_data

    settings_doc = settings_document(settings)
    digest = settings_digest(settings)
    final = history[-1]
    summary = {"seed": seed, "settings_sha256_16": digest, "epochs": final.epoch,
               "cost_learn_eq13": final.cost_learn, "cost_test_eq13": final.cost_test,
               "accuracy_learn_percent": final.accuracy_learn, "accuracy_test_percent": final.accuracy_test,
               "learning_paths": int(learn.features.shape[0]), "testing_paths": int(test.features.shape[0]),
               "planner_references": planner_note}
    model = MernnModel(weights=weights, layout=net.layout, input_scale=scale, input_clip=net.input_clip,
                       wheel_base=robot.wheel_base, max_wheel_speed=vmax, sample_time=dt, training=summary)
    progress("closed-loop evaluation on unseen random references ...")
    held_out = held_out_evaluation(model, settings, rng_eval)
    t_total = time.perf_counter() - t_start
    report_doc = {
        "summary": summary,
        "held_out_tracking": held_out,
        "timing_s": {"data": t_data, "training": t_train, "total": t_total},
        "machine": {"python": platform.python_version(), "machine": platform.machine(),
                    "processor": platform.processor()},
        "settings": settings_doc,
        "history": [h.as_dict() for h in history],
    }
    return model, report_doc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrnav_controller.train",
                                 description="Train the MERNN tracking controller offline (backpropagation) and "
                                             "write the model, its training report and figures.")
    ap.add_argument("--config", required=True, help="training YAML (config/training.yaml)")
    ap.add_argument("--out", required=True, help="model file to write (.json)")
    ap.add_argument("--seed", type=int, default=None, help="random seed, >= 0 (overrides the config's seed)")
    ap.add_argument("--layout", default=None, help="input layout (overrides network.layout: paper, ik, ik_errors)")
    ap.add_argument("--no-randomisation", action="store_true",
                    help="train without domain randomisation (randomisation.fraction = 0): the clean-trained model")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    args = ap.parse_args(argv)
    try:
        settings = load_settings(args.config)
        if args.seed is not None:
            settings = dataclasses.replace(settings, seed=args.seed)
        if args.layout is not None:
            settings = dataclasses.replace(settings, network=dataclasses.replace(settings.network,
                                                                                 layout=args.layout))
        if args.no_randomisation:
            settings = dataclasses.replace(settings, randomisation=dataclasses.replace(settings.randomisation,
                                                                                       fraction=0.0))
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    stem = out.with_suffix("")
    report_path, figures = Path(f"{stem}_report.json"), (Path(f"{stem}_mse.png"), Path(f"{stem}_accuracy.png"))
    try:  # the model and every file beside it, before the training
        check_output_files((("--out", out, (".json",)), ("the report", report_path, ()),
                            *(() if args.no_plots else (("a figure", f, ()) for f in figures))),
                           inputs=(("--config", args.config),))
    except OutputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    model, report = run_training(settings)
    save_model(model, out)
    report_path.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    if not args.no_plots:
        from mrnav_controller.plot import plot_training

        plot_training(report["history"], *figures)
    ho = report["held_out_tracking"]
    _log(f"wrote {out} and {report_path} in {report['timing_s']['total']:.0f} s; held-out max |e| clean "
         f"{100 * max(ho['clean']['max_abs_error_x_m'], ho['clean']['max_abs_error_y_m']):.2f} cm, "
         f"offset after 5 s {100 * ho['offset']['max_position_error_after_5s_m']:.2f} cm, "
         f"noise {100 * max(ho['noise']['max_abs_error_x_m'], ho['noise']['max_abs_error_y_m']):.2f} cm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
