"""Figures of training (paper Figs. 8, 9) and tracking (Figs. 12 to 16). matplotlib (Agg), imported lazily."""
from __future__ import annotations

from pathlib import Path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_training(history: list[dict], mse_png: Path, accuracy_png: Path) -> None:
    """Cost of Eq. 13 and MSE per epoch (Fig. 8), and learning accuracy per epoch (Fig. 9)."""
    plt = _pyplot()
    epochs = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(epochs, [h["cost_learn"] for h in history], label="learning set, cost of Eq. 13 [m/s]")
    ax.semilogy(epochs, [h["cost_test"] for h in history], label="testing set, cost of Eq. 13 [m/s]")
    ax.semilogy(epochs, [h["mse_learn"] for h in history], "--", label="learning set, MSE [(m/s)^2]")
    ax.semilogy(epochs, [h["mse_test"] for h in history], "--", label="testing set, MSE [(m/s)^2]")
    ax.set_xlabel("epoch")
    ax.set_title("Performance index of the MERNN (cf. paper Fig. 8)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(mse_png, dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(epochs, [h["accuracy_learn"] for h in history], label="learning set")
    ax.plot(epochs, [h["accuracy_test"] for h in history], label="testing set")
    ax.set_xlabel("epoch")
    ax.set_ylabel("accuracy [%]")
    ax.set_ylim(max(0.0, min(h["accuracy_test"] for h in history[len(history) // 10:]) - 1.0), 100.0)
    ax.set_title("Learning accuracy 100 (1 - sum|dV| / sum|V_ref|) (cf. paper Fig. 9)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(accuracy_png, dpi=110)
    plt.close(fig)


def plot_tracking(run, path: Path, title: str = "") -> None:
    """One figure: desired vs actual path (Fig. 12), x/y/yaw errors over time (Figs. 13-15), wheel speeds (Fig. 16).

    ``run`` is a :class:`mrnav_controller.evaluation.tracking.TrackingRun`. The reference's turns in place
    (a ``t,x,y,yaw`` reference's), driven by the in-place rotation law, are shaded in the wheel-speed panel.
    """
    from mrnav_sim.model.turn_errors import turn_in_place_steps

    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    ax.plot(run.ref_poses[:, 0], run.ref_poses[:, 1], "b-", label="desired path")
    ax.plot(run.poses[:, 0], run.poses[:, 1], "r--", label="actual path")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.axis("equal")
    ax.legend()
    ax.set_title("Desired and actual path (Fig. 12)")
    e = run.errors
    ax = axes[0, 1]
    ax.plot(run.t, 100 * e[:, 0], label="x error [cm]")
    ax.plot(run.t, 100 * e[:, 1], label="y error [cm]")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error [cm]")
    ax.legend()
    ax.grid(True, alpha=0.3)
    ax.set_title("Position errors, reference - robot (Figs. 13-15)")
    ax = axes[1, 0]
    ax.plot(run.t, e[:, 2], "g")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("yaw error [rad]")
    ax.grid(True, alpha=0.3)
    ax.set_title("Orientation error (Figs. 13-15)")
    ax = axes[1, 1]
    ax.plot(run.t[:-1], run.commands[:, 0], label="left wheel")
    ax.plot(run.t[:-1], run.commands[:, 1], label="right wheel")
    turning = [False, *turn_in_place_steps(run.ref_poses), False]  # step k spans t[k] .. t[k+1]
    starts = [k for k in range(len(turning) - 1) if turning[k + 1] and not turning[k]]
    ends = [k for k in range(len(turning) - 1) if turning[k] and not turning[k + 1]]
    for n, (a, b) in enumerate(zip(starts, ends)):
        ax.axvspan(run.t[a], run.t[b], color="0.5", alpha=0.15, lw=0,
                   label="turn in place (rotation law)" if n == 0 else None)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("wheel rim speed [m/s]")
    ax.legend()
    ax.grid(True, alpha=0.3)
    ax.set_title("Wheel speeds (Fig. 16)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_turns(runs: dict, png: Path, title: str = "", around: float = 0.15) -> None:
    """A start turned in place versus not: paths within ``around`` [m] of the start (left) and headings
    (unwrapped) over time (right).

    ``runs`` maps a label to a :class:`mrnav_controller.evaluation.turn_tracking.SessionRun`.
    """
    import numpy as np

    plt = _pyplot()
    fig, (ax, ay) = plt.subplots(1, 2, figsize=(11, 4.2))
    for k, (label, run) in enumerate(runs.items()):
        color = f"C{k}"
        ok = np.all(np.isfinite(run.ref_poses), axis=1)
        ax.plot(run.path[:, 0], run.path[:, 1], "--", color=color, lw=1, alpha=0.7)
        ax.plot(run.poses[:, 0], run.poses[:, 1], "-", color=color, lw=1.6, label=f"{label}: robot")
        yaw = np.unwrap(run.poses[:, 2])
        ref_yaw = np.unwrap(run.ref_poses[ok, 2])
        ref_yaw += 2 * np.pi * np.round((yaw[ok][0] - ref_yaw[0]) / (2 * np.pi))
        ay.plot(run.t[ok], ref_yaw, "--", color=color, lw=1, label=f"{label}: reference yaw")
        ay.plot(run.t, yaw, "-", color=color, lw=1.6, label=f"{label}: robot yaw")
        if np.any(run.turning):
            ay.fill_between(run.t, yaw.min(), yaw.max(), where=run.turning, color=color, alpha=0.08, step="pre")
    start = next(iter(runs.values())).path[0]
    ax.set_xlim(start[0] - around, start[0] + around)
    ax.set_ylim(start[1] - around, start[1] + around)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"paths within {100 * around:.0f} cm of the start (dashed: the plan's)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ay.set_xlabel("t [s]")
    ay.set_ylabel("yaw [rad]")
    ay.set_title("headings (shaded: turning in place)")
    ay.grid(True, alpha=0.3)
    ay.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
