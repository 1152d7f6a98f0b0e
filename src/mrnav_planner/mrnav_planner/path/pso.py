"""Particle swarm optimisation, Eqs. 4 and 5 of the paper (Kennedy and Eberhart), seeded.

::

    V_j(N+1) = w V_j(N) + c1 r1 (P_jbest(N) - X_j(N)) + c2 r2 (G_best(N) - X_j(N))   (Eq. 4)
    X_j(N+1) = X_j(N) + V_j(N+1)                                                     (Eq. 5)

with ``r1``, ``r2`` uniform in [0, 1] drawn per particle and per dimension,
defaults w = 0.751, c1 = c2 = 1.75 (Table 2) and at most 50 iterations. The
problem is a minimisation (the paper's "fitness" is a cost here: path length
plus collision penalty). Positions are clipped to the box ``[lo, hi]`` (the
bounds the quarter-orbit path gives) and velocities to the box width. The
global best is the whole swarm's best (star topology). The run stops early
when the best cost has improved by less than ``tolerance`` (relative) for
``patience`` iterations; the number of iterations used is reported, like the
paper's Table 3.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np


@dataclass(frozen=True)
class PSOResult:
    """Best position (D,), its cost, best cost after each iteration (iterations + 1,), iterations used,
    and every particle's personal best (P, D) with its cost (P,)."""

    best: np.ndarray
    cost: float
    history: tuple[float, ...]
    iterations: int
    personal: np.ndarray
    personal_cost: np.ndarray


def minimise(cost: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
             rng: np.random.Generator, *, x0: Optional[np.ndarray] = None, particles: int = 30,
             max_iterations: int = 50, inertia: float = 0.751, c1: float = 1.75, c2: float = 1.75,
             tolerance: float = 1e-4, patience: int = 8) -> PSOResult:
    """Minimise ``cost`` over the box ``[lo, hi]`` (each (D,)) with Eqs. 4 and 5.

    Parameters
    ----------
    cost : callable
        Maps positions (P, D) to costs (P,); vectorised over particles.
    lo, hi : (D,) arrays
        Search bounds.
    rng : numpy Generator
        The only source of randomness (same seed, same result).
    x0 : (D,) array, optional
        A known feasible position; it becomes particle 0, so the result is never worse than it.

    Returns
    -------
    PSOResult
        ``history[0]`` is the best cost of the initial swarm, ``history[N]`` after iteration N.
    """
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    dim = lo.shape[0]
    x = lo + rng.random((particles, dim)) * (hi - lo)
    if x0 is not None:
        x[0] = np.clip(x0, lo, hi)
    vmax = hi - lo
    v = (rng.random((particles, dim)) - 0.5) * 0.2 * vmax
    f = cost(x)
    pbest, pcost = x.copy(), f.copy()
    g = int(np.argmin(pcost))
    gbest, gcost = pbest[g].copy(), float(pcost[g])
    history = [gcost]
    stall = 0
    it = 0
    for it in range(1, max_iterations + 1):
        r1 = rng.random((particles, dim))
        r2 = rng.random((particles, dim))
        v = inertia * v + c1 * r1 * (pbest - x) + c2 * r2 * (gbest - x)    # Eq. 4
        v = np.clip(v, -vmax, vmax)
        x = np.clip(x + v, lo, hi)                                         # Eq. 5
        f = cost(x)
        better = f < pcost
        pbest[better], pcost[better] = x[better], f[better]
        g = int(np.argmin(pcost))
        previous = gcost
        if pcost[g] < gcost:
            gbest, gcost = pbest[g].copy(), float(pcost[g])
        history.append(gcost)
        stall = stall + 1 if previous - gcost <= tolerance * max(abs(previous), 1e-12) else 0
        if stall >= patience:
            break
    return PSOResult(best=gbest, cost=gcost, history=tuple(history), iterations=it, personal=pbest,
                     personal_cost=pcost)
