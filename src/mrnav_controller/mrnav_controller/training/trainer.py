"""Offline training of the MERNN by backpropagation through time (BPTT), with the paper's cost.

Pure numpy (+ scipy for the optional L-BFGS polish), no ROS.

Cost
----
For one path p of M samples with teacher wheel speeds ``V_ref`` and network
outputs ``V_model`` [m/s], Eq. 12::

    C_p = (1/M) sum_j sqrt((V_L,ref - V_L,model)^2 + (V_R,ref - V_R,model)^2 + eps^2)

(``eps`` [m/s], tiny, makes the norm differentiable at zero; the paper's
Eq. 12 is ``eps = 0``), and Eq. 13 sums the paths: ``C = sum_p C_p``. The
paper calls C an MSE; it is a mean *Euclidean norm* of the wheel-speed error
[m/s]. We record it (``cost``) and also the true mean squared error per
wheel (``mse`` [(m/s)^2]).

Learning accuracy (percent), as in the paper's Fig. 9::

    accuracy = 100 * (1 - sum_j ||V_ref - V_model|| / sum_j ||V_ref||)

i.e. one minus the relative wheel-speed error over all samples of a set,
clipped to [0, 100]: 100 % means the network reproduces the teacher exactly.

Data split: paths are split half and half into a learning set (used for the
gradient) and a testing set (only evaluated), as in the paper.

Gradients are exact BPTT through the whole path from a zero context (the
policy is reset at the start of every path); :func:`loss_and_grad` is
checked against finite differences in the tests. The optimiser is Adam on
mini-batches of paths with a cosine learning-rate decay, optionally followed
by full-batch L-BFGS.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Callable, Optional

import numpy as np

from mrnav_controller.network.mernn import MernnWeights, PARAM_NAMES


@dataclass(frozen=True)
class TrainConfig:
    """Optimiser settings. ``lr`` [1/epoch units], ``eps`` [m/s]."""

    epochs: int = 300
    batch_size: int = 64
    lr: float = 0.01
    lr_final: float = 0.0005
    eps: float = 1e-4
    lbfgs_iterations: int = 0
    eval_every: int = 1


@dataclass
class EpochRecord:
    """Metrics of one epoch on the learning and testing sets (see the module docstring)."""

    epoch: int
    cost_learn: float
    cost_test: float
    mse_learn: float
    mse_test: float
    accuracy_learn: float
    accuracy_test: float

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def split_half(n_paths: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random half/half split of path indices into (learning, testing)."""
    order = rng.permutation(n_paths)
    half = n_paths // 2
    return np.sort(order[:half]), np.sort(order[half:])


def forward(weights: MernnWeights, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the network over whole paths from a zero state.

    Parameters
    ----------
    x : (N, L, I) normalised inputs

    Returns
    -------
    y : (N, L, 2) normalised outputs
    hidden : (N, L, J) hidden outputs h(k)
    context : (N, L, J) context values h_c(k)
    """
    n, length, _ = x.shape
    j = weights.n_hidden
    pre = x @ weights.UH.T + weights.b_h
    hidden = np.empty((n, length, j))
    context = np.empty((n, length, j))
    c = np.zeros((n, j))
    h = np.zeros((n, j))
    uc_t = weights.UC.T
    for t in range(length):
        c = weights.alpha * c + weights.beta * h
        h = np.tanh(0.5 * (pre[:, t] + c @ uc_t))
        hidden[:, t] = h
        context[:, t] = c
    y = hidden @ weights.VO.T + weights.b_o
    return y, hidden, context


def path_costs(y: np.ndarray, target: np.ndarray, scale: float, eps: float = 0.0) -> np.ndarray:
    """Eq. 12 per path (N,) [m/s]; ``y`` and ``target`` normalised (N, L, 2), ``scale`` = max wheel speed."""
    r = (y - target) * scale
    return np.mean(np.sqrt(np.sum(r * r, axis=-1) + eps * eps), axis=1)


def set_metrics(y: np.ndarray, target: np.ndarray, scale: float) -> tuple[float, float, float]:
    """(Eq. 13 cost [m/s], MSE [(m/s)^2], accuracy [%]) of a set of paths."""
    r = (y - target) * scale
    norm = np.sqrt(np.sum(r * r, axis=-1))
    ref = np.sqrt(np.sum((target * scale) ** 2, axis=-1))
    cost = float(np.sum(np.mean(norm, axis=1)))
    mse = float(np.mean(r * r))
    acc = 100.0 * (1.0 - float(np.sum(norm)) / max(float(np.sum(ref)), 1e-12))
    return cost, mse, min(100.0, max(0.0, acc))


def loss_and_grad(weights: MernnWeights, x: np.ndarray, target: np.ndarray, scale: float,
                  eps: float) -> tuple[float, dict[str, np.ndarray]]:
    """Eq. 13 cost (sum over paths of Eq. 12) and its exact gradient by BPTT.

    Parameters
    ----------
    weights : MernnWeights
    x : (N, L, I) normalised inputs
    target : (N, L, 2) normalised teacher outputs
    scale : float
        Max wheel speed [m/s] (normalised units to m/s).
    eps : float
        Smoothing of the norm [m/s], > 0.

    Returns
    -------
    cost : float [m/s]
    grads : dict of arrays shaped like ``weights.as_dict()``
    """
    n, length, _ = x.shape
    y, hidden, context = forward(weights, x)
    r = (y - target) * scale
    norm = np.sqrt(np.sum(r * r, axis=-1) + eps * eps)
    cost = float(np.sum(np.mean(norm, axis=1)))
    g_y = (r / norm[..., None]) * (scale / length)          # d cost / d y, (N, L, 2)
    g_vo = np.einsum("nlo,nlj->oj", g_y, hidden)
    g_bo = g_y.sum(axis=(0, 1))
    g_h_out = g_y @ weights.VO                              # (N, L, J)
    g_net = np.empty_like(hidden)
    j = weights.n_hidden
    dc_next = np.zeros((n, j))
    uc = weights.UC
    for t in range(length - 1, -1, -1):
        h = hidden[:, t]
        dh = g_h_out[:, t] + weights.beta * dc_next
        dnet = dh * (0.5 * (1.0 - h * h))
        g_net[:, t] = dnet
        dc_next = dnet @ uc + weights.alpha * dc_next
    g_uh = np.einsum("nlj,nli->ji", g_net, x)
    g_uc = np.einsum("nlj,nlk->jk", g_net, context)
    g_bh = g_net.sum(axis=(0, 1))
    return cost, {"UH": g_uh, "UC": g_uc, "b_h": g_bh, "VO": g_vo, "b_o": g_bo}


def _flatten(weights: MernnWeights) -> np.ndarray:
    return np.concatenate([getattr(weights, name).ravel() for name in PARAM_NAMES])


def _unflatten(weights: MernnWeights, flat: np.ndarray) -> MernnWeights:
    arrays = {}
    i = 0
    for name in PARAM_NAMES:
        shape = getattr(weights, name).shape
        size = int(np.prod(shape))
        arrays[name] = flat[i:i + size].reshape(shape)
        i += size
    return weights.replace(**arrays)


@dataclass
class TrainResult:
    """Trained weights and the per-epoch history."""

    weights: MernnWeights
    history: list[EpochRecord] = field(default_factory=list)
    seconds: float = 0.0


def train(weights: MernnWeights, x_learn: np.ndarray, y_learn: np.ndarray, x_test: np.ndarray,
          y_test: np.ndarray, scale: float, cfg: TrainConfig, rng: np.random.Generator,
          progress: Optional[Callable[[EpochRecord], None]] = None, epoch_offset: int = 0) -> TrainResult:
    """Adam with mini-batches of paths and cosine learning-rate decay, then optional L-BFGS.

    Deterministic for a seeded ``rng``. ``progress`` is called after every
    evaluated epoch.
    """
    start = time.perf_counter()
    params = {k: v.copy() for k, v in weights.as_dict().items()}
    m = {k: np.zeros_like(v) for k, v in params.items()}
    v2 = {k: np.zeros_like(v) for k, v in params.items()}
    b1, b2, adam_eps = 0.9, 0.999, 1e-8
    n = x_learn.shape[0]
    history: list[EpochRecord] = []
    it = 0
    current = weights
    for epoch in range(cfg.epochs):
        frac = epoch / max(1, cfg.epochs - 1)
        lr = cfg.lr_final + 0.5 * (cfg.lr - cfg.lr_final) * (1.0 + math.cos(math.pi * frac))
        order = rng.permutation(n)
        for b0 in range(0, n, cfg.batch_size):
            idx = order[b0:b0 + cfg.batch_size]
            _, grads = loss_and_grad(current, x_learn[idx], y_learn[idx], scale, cfg.eps)
            it += 1
            for k in params:
                g = grads[k] / len(idx)
                m[k] = b1 * m[k] + (1 - b1) * g
                v2[k] = b2 * v2[k] + (1 - b2) * g * g
                mhat = m[k] / (1 - b1 ** it)
                vhat = v2[k] / (1 - b2 ** it)
                params[k] = params[k] - lr * mhat / (np.sqrt(vhat) + adam_eps)
            current = weights.replace(**params)
        if (epoch + 1) % cfg.eval_every == 0 or epoch == cfg.epochs - 1:
            history.append(evaluate(current, x_learn, y_learn, x_test, y_test, scale, epoch_offset + epoch + 1))
            if progress:
                progress(history[-1])
    if cfg.lbfgs_iterations > 0:
        from scipy.optimize import minimize

        def fun(flat):
            cost, grads = loss_and_grad(_unflatten(current, flat), x_learn, y_learn, scale, cfg.eps)
            return cost / n, np.concatenate([grads[k].ravel() for k in PARAM_NAMES]) / n

        res = minimize(fun, _flatten(current), jac=True, method="L-BFGS-B",
                       options={"maxiter": cfg.lbfgs_iterations})
        current = _unflatten(current, res.x)
        history.append(evaluate(current, x_learn, y_learn, x_test, y_test, scale,
                                epoch_offset + cfg.epochs + 1))
        if progress:
            progress(history[-1])
    return TrainResult(weights=current, history=history, seconds=time.perf_counter() - start)


def evaluate(weights: MernnWeights, x_learn, y_learn, x_test, y_test, scale: float, epoch: int) -> EpochRecord:
    """Metrics of ``weights`` on both sets."""
    cl, ml, al = set_metrics(forward(weights, x_learn)[0], y_learn, scale)
    ct, mt, at = set_metrics(forward(weights, x_test)[0], y_test, scale)
    return EpochRecord(epoch=epoch, cost_learn=cl, cost_test=ct, mse_learn=ml, mse_test=mt,
                       accuracy_learn=al, accuracy_test=at)
