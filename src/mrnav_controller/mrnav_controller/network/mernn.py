"""The modified Elman recurrent network (MERNN) of the paper, Eqs. 7 to 11, and its policy object.

Pure numpy, no ROS.

Network
-------
For one sample k, with normalised input vector ``D(k)`` (I,), hidden output
``h(k)`` (J,) and context ``h_c(k)`` (J,)::

    h_c(k)  = alpha * h_c(k-1) + beta * h(k-1)              (Eq. 8, h_c(0) = 0, h(-1) = 0)
    net(k)  = UH @ D(k) + UC @ h_c(k) + b_h                 (Eq. 7)
    h(k)    = H(net(k)),  H(n) = 2 / (1 + exp(-n)) - 1       (Eqs. 9, 10; H(n) = tanh(n / 2))
    y(k)    = VO @ h(k) + b_o                               (Eq. 11, linear output)

``y`` (2,) are the normalised wheel rim speeds ``[v_left, v_right] / v_max``.

Differences from the paper, on purpose:

- Eq. 7 and Eq. 11 are printed without biases. Without them the network is an
  odd function of its inputs (H is odd), which a tracking law is not (for
  example ``v = v_ref * cos(e_theta) + k ex`` keeps its sign when ``e_theta``
  flips), so both layers carry a bias (``b_h``, ``b_o``), equivalent to a
  constant input of 1.
- ``alpha`` and ``beta`` are *fixed* hyper-parameters (configuration, stored
  in the model file), not learned: Eq. 8 describes them as gains chosen in
  (0, 1), and keeping them fixed keeps the context layer a stable first-order
  filter (``|h_c| <= beta / (1 - alpha)``) whatever the training does.

Shapes: ``UH`` (J, I), ``UC`` (J, J), ``b_h`` (J,), ``VO`` (2, J), ``b_o`` (2,).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

N_OUTPUTS = 2
PARAM_NAMES = ("UH", "UC", "b_h", "VO", "b_o")


def bipolar_sigmoid(net: np.ndarray) -> np.ndarray:
    """Eq. 9: ``H(net) = 2 / (1 + exp(-net)) - 1``, computed as ``tanh(net / 2)`` (same value, no overflow)."""
    return np.tanh(0.5 * np.asarray(net, dtype=float))


@dataclass(frozen=True)
class MernnWeights:
    """Weights of one network (see the module docstring for the equations and shapes).

    Attributes
    ----------
    UH : (J, I) array
        Input-to-hidden weights (Eq. 7).
    UC : (J, J) array
        Context-to-hidden weights (Eq. 7).
    b_h : (J,) array
        Hidden bias.
    VO : (2, J) array
        Hidden-to-output weights (Eq. 11).
    b_o : (2,) array
        Output bias.
    alpha, beta : float
        Context self-feedback gain and hidden-to-context gain of Eq. 8, in (0, 1).
    """

    UH: np.ndarray
    UC: np.ndarray
    b_h: np.ndarray
    VO: np.ndarray
    b_o: np.ndarray
    alpha: float
    beta: float

    def __post_init__(self) -> None:
        j, i = np.shape(self.UH)
        expected = {"UH": (j, i), "UC": (j, j), "b_h": (j,), "VO": (N_OUTPUTS, j), "b_o": (N_OUTPUTS,)}
        for name, shape in expected.items():
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise ValueError(f"MERNN weight {name} must have shape {shape}, got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"MERNN weight {name} contains NaN or infinite values")
            object.__setattr__(self, name, value)
        for name in ("alpha", "beta"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not (0.0 < float(value) < 1.0):
                raise ValueError(f"MERNN {name} must be a number in (0, 1), got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def n_inputs(self) -> int:
        return int(self.UH.shape[1])

    @property
    def n_hidden(self) -> int:
        return int(self.UH.shape[0])

    def as_dict(self) -> dict[str, np.ndarray]:
        """The trainable arrays by name (``PARAM_NAMES``)."""
        return {name: getattr(self, name) for name in PARAM_NAMES}

    def replace(self, **arrays: np.ndarray) -> "MernnWeights":
        """A copy with some arrays replaced."""
        values = {**self.as_dict(), **arrays}
        return MernnWeights(alpha=self.alpha, beta=self.beta, **values)


def init_weights(n_inputs: int, n_hidden: int, alpha: float, beta: float, rng: np.random.Generator,
                 scale: float = 1.0) -> MernnWeights:
    """Random initial weights (Glorot-like scaling), deterministic for a seeded ``rng``."""
    uh = rng.normal(0.0, scale * math.sqrt(2.0 / (n_inputs + n_hidden)), (n_hidden, n_inputs))
    uc = rng.normal(0.0, 0.1 * scale / math.sqrt(n_hidden), (n_hidden, n_hidden))
    vo = rng.normal(0.0, scale * math.sqrt(2.0 / (n_hidden + N_OUTPUTS)), (N_OUTPUTS, n_hidden))
    return MernnWeights(UH=uh, UC=uc, b_h=np.zeros(n_hidden), VO=vo, b_o=np.zeros(N_OUTPUTS),
                        alpha=alpha, beta=beta)


@dataclass(frozen=True)
class MernnState:
    """Recurrent state between two samples: context ``h_c(k-1)`` and hidden output ``h(k-1)``, both (J,)."""

    context: np.ndarray
    hidden: np.ndarray

    @staticmethod
    def zeros(n_hidden: int) -> "MernnState":
        """The state at the start of a path (Eq. 8 with zero history)."""
        return MernnState(context=np.zeros(n_hidden), hidden=np.zeros(n_hidden))


def forward_step(weights: MernnWeights, d: np.ndarray, state: MernnState) -> tuple[np.ndarray, MernnState]:
    """One sample of Eqs. 7 to 11 for a normalised input ``d`` (I,) or a batch (B, I).

    Returns the normalised output (2,) or (B, 2) and the new state. This is the
    reference implementation used by the trainer's tests; :class:`MernnPolicy`
    is the fast single-robot version.
    """
    context = weights.alpha * state.context + weights.beta * state.hidden
    net = d @ weights.UH.T + context @ weights.UC.T + weights.b_h
    hidden = bipolar_sigmoid(net)
    y = hidden @ weights.VO.T + weights.b_o
    return y, MernnState(context=context, hidden=hidden)


class MernnPolicy:
    """A trained network as a control policy with explicit state.

    ``step(inputs, state) -> (wheel_speeds, state)``: ``inputs`` are the raw
    (physical-unit) feature vector of the model's input layout (see
    :mod:`mrnav_controller.network.features`); they are normalised with the model's
    scales, passed through the network, and the output is scaled back to
    wheel rim speeds [m/s] and clamped to ``max_wheel_speed`` (both wheels
    scaled by the same factor, which keeps the curvature). The policy holds
    no mutable state: the caller owns ``state`` and starts each path from
    :meth:`reset`.

    Parameters
    ----------
    weights : MernnWeights
    input_scale : (I,) array
        Raw input divided by this is the network input (physical units per unit).
    input_clip : float
        Normalised inputs are clipped to ``[-input_clip, input_clip]`` (guards
        against far-out-of-distribution errors).
    max_wheel_speed : float
        Output scale and clamp [m/s].
    """

    def __init__(self, weights: MernnWeights, input_scale: np.ndarray, input_clip: float,
                 max_wheel_speed: float) -> None:
        self.weights = weights
        self.input_scale = np.asarray(input_scale, dtype=float)
        if self.input_scale.shape != (weights.n_inputs,) or np.any(self.input_scale <= 0):
            raise ValueError(f"input_scale must be {weights.n_inputs} positive numbers, got {input_scale!r}")
        self.input_clip = float(input_clip)
        self.max_wheel_speed = float(max_wheel_speed)
        # Pre-folded arrays for a cheap step.
        self._inv_scale = 1.0 / self.input_scale
        self._uh = 0.5 * weights.UH          # tanh(net / 2) = tanh(0.5 UH d + 0.5 UC c + 0.5 b)
        self._uc = 0.5 * weights.UC
        self._bh = 0.5 * weights.b_h
        self._vo = weights.VO * self.max_wheel_speed
        self._bo = weights.b_o * self.max_wheel_speed
        self._alpha = weights.alpha
        self._beta = weights.beta

    @property
    def n_inputs(self) -> int:
        return self.weights.n_inputs

    def reset(self) -> MernnState:
        """The zero state for the start of a new path."""
        return MernnState.zeros(self.weights.n_hidden)

    def step(self, inputs: np.ndarray, state: MernnState) -> tuple[np.ndarray, MernnState]:
        """One control sample.

        Parameters
        ----------
        inputs : (I,) array
            Raw features of the model's layout (physical units).
        state : MernnState
            State returned by the previous call (or :meth:`reset`).

        Returns
        -------
        wheel_speeds : (2,) array [m/s]
            ``[v_left, v_right]``, clamped to ``max_wheel_speed``.
        state : MernnState
        """
        d = np.minimum(np.maximum(inputs * self._inv_scale, -self.input_clip), self.input_clip)  # np.clip: 3x slower
        context = self._alpha * state.context + self._beta * state.hidden
        hidden = np.tanh(self._uh @ d + self._uc @ context + self._bh)
        out = self._vo @ hidden + self._bo
        peak = max(abs(out[0]), abs(out[1]))
        if peak > self.max_wheel_speed:
            out = out * (self.max_wheel_speed / peak)
        return out, MernnState(context=context, hidden=hidden)

    def raw_step(self, inputs: np.ndarray, state: MernnState) -> tuple[np.ndarray, MernnState]:
        """Like :meth:`step` but without the clamp (to count saturations)."""
        d = np.minimum(np.maximum(inputs * self._inv_scale, -self.input_clip), self.input_clip)  # np.clip: 3x slower
        context = self._alpha * state.context + self._beta * state.hidden
        hidden = np.tanh(self._uh @ d + self._uc @ context + self._bh)
        return self._vo @ hidden + self._bo, MernnState(context=context, hidden=hidden)
