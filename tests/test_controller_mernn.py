"""MERNN core: hand-computed forward pass, policy clamp and reset, BPTT gradient check, training lowers the cost."""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_controller.network.mernn import MernnPolicy, MernnState, MernnWeights, bipolar_sigmoid, forward_step, init_weights
from mrnav_controller.training.trainer import TrainConfig, forward, loss_and_grad, path_costs, set_metrics, train

LN3 = math.log(3.0)


def hand_weights() -> MernnWeights:
    # I = 2 inputs, J = 2 hidden units, alpha = beta = 0.5.
    return MernnWeights(UH=np.array([[1.0, 0.0], [0.0, 2.0]]), UC=np.array([[0.5, 0.0], [0.0, 0.0]]),
                        b_h=np.zeros(2), VO=np.array([[1.0, 1.0], [1.0, -1.0]]), b_o=np.array([0.1, 0.0]),
                        alpha=0.5, beta=0.5)


def test_bipolar_sigmoid_is_eq9():
    for n in (-3.0, -0.2, 0.0, 0.7, 4.0):
        assert bipolar_sigmoid(n) == pytest.approx(2.0 / (1.0 + math.exp(-n)) - 1.0, abs=1e-15)
    # H(ln 3) = 2 / (1 + 1/3) - 1 = 1/2 (used below).
    assert bipolar_sigmoid(LN3) == pytest.approx(0.5, abs=1e-15)


def test_forward_two_steps_by_hand():
    w = hand_weights()
    # Step 0: h_c(0) = 0.5*0 + 0.5*0 = 0; net = UH D = [ln3, 0]; h = [H(ln3), H(0)] = [0.5, 0];
    #         y = VO h + b_o = [0.5 + 0 + 0.1, 0.5 - 0] = [0.6, 0.5].
    d0 = np.array([LN3, 0.0])
    y0, s0 = forward_step(w, d0, MernnState.zeros(2))
    np.testing.assert_allclose(s0.context, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(s0.hidden, [0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(y0, [0.6, 0.5], atol=1e-15)
    # Step 1: h_c(1) = 0.5*[0, 0] + 0.5*[0.5, 0] = [0.25, 0]; UC h_c = [0.125, 0].
    #         D = [ln3 - 0.125, -ln3/2] gives net = [ln3 - 0.125 + 0.125, 2*(-ln3/2)] = [ln3, -ln3],
    #         h = [0.5, -0.5]; y = [0.5 - 0.5 + 0.1, 0.5 + 0.5] = [0.1, 1.0].
    d1 = np.array([LN3 - 0.125, -LN3 / 2.0])
    y1, s1 = forward_step(w, d1, s0)
    np.testing.assert_allclose(s1.context, [0.25, 0.0], atol=1e-15)
    np.testing.assert_allclose(s1.hidden, [0.5, -0.5], atol=1e-15)
    np.testing.assert_allclose(y1, [0.1, 1.0], atol=1e-14)
    # The trainer's whole-path forward agrees.
    y, hidden, context = forward(w, np.stack([d0, d1])[None])
    np.testing.assert_allclose(y[0], [[0.6, 0.5], [0.1, 1.0]], atol=1e-14)
    np.testing.assert_allclose(context[0, 1], [0.25, 0.0], atol=1e-15)


def test_policy_scales_clamps_and_resets():
    w = hand_weights()
    # Raw inputs are divided by the scale: scale 2 and raw 2*D give the same network input as above.
    policy = MernnPolicy(w, input_scale=np.array([2.0, 2.0]), input_clip=10.0, max_wheel_speed=2.0)
    s = policy.reset()
    out0, s = policy.step(2.0 * np.array([LN3, 0.0]), s)
    np.testing.assert_allclose(out0, [1.2, 1.0], atol=1e-14)   # y0 * max_wheel_speed
    out1, s = policy.step(2.0 * np.array([LN3 - 0.125, -LN3 / 2.0]), s)
    np.testing.assert_allclose(out1, [0.2, 2.0], atol=1e-13)   # peak exactly at the limit: not scaled
    # A new path starts from the zero state again: the first output repeats.
    again, _ = policy.step(2.0 * np.array([LN3, 0.0]), policy.reset())
    np.testing.assert_allclose(again, out0, atol=1e-15)
    # Clamp: an output bias of 3 (x 2 m/s) is scaled down to the limit keeping the left/right ratio.
    big = MernnPolicy(w.replace(b_o=np.array([3.0, 1.5])), np.ones(2), 10.0, max_wheel_speed=1.0)
    out, _ = big.step(np.zeros(2), big.reset())
    assert max(abs(out)) == pytest.approx(1.0)
    assert out[0] / out[1] == pytest.approx(2.0)


def test_bptt_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    w = init_weights(4, 5, 0.4, 0.6, rng)
    w = w.replace(UC=rng.normal(0, 0.5, (5, 5)), b_h=rng.normal(0, 0.3, 5), b_o=rng.normal(0, 0.3, 2))
    x = rng.normal(0, 1, (3, 6, 4))
    y = rng.normal(0, 0.5, (3, 6, 2))
    _, grads = loss_and_grad(w, x, y, 1.3, 1e-3)
    h = 1e-6
    for name, g in grads.items():
        a = getattr(w, name)
        num = np.zeros_like(a)
        for idx in np.ndindex(a.shape):
            ap, am = a.copy(), a.copy()
            ap[idx] += h
            am[idx] -= h
            num[idx] = (loss_and_grad(w.replace(**{name: ap}), x, y, 1.3, 1e-3)[0]
                        - loss_and_grad(w.replace(**{name: am}), x, y, 1.3, 1e-3)[0]) / (2 * h)
        np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-8, err_msg=name)


def test_cost_is_eq12_summed_over_paths():
    y = np.zeros((2, 2, 2))
    target = np.array([[[3.0, 4.0], [0.0, 0.0]], [[1.0, 0.0], [1.0, 0.0]]])
    # Path 0: norms 5 and 0 -> mean 2.5; path 1: norms 1 and 1 -> mean 1; Eq. 13 sum 3.5.
    np.testing.assert_allclose(path_costs(y, target, 1.0), [2.5, 1.0])
    cost, mse, acc = set_metrics(target * 0.9, target, 1.0)
    assert cost == pytest.approx(0.35)
    assert acc == pytest.approx(90.0)


def test_training_on_a_tiny_set_lowers_the_cost():
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, (8, 20, 3))
    target = 0.3 * np.tanh(x[..., :2] - 0.5 * x[..., 2:3])   # a smooth map the network can learn
    w0 = init_weights(3, 6, 0.5, 0.5, np.random.default_rng(1))
    before = loss_and_grad(w0, x[:4], target[:4], 1.0, 1e-4)[0]
    res = train(w0, x[:4], target[:4], x[4:], target[4:], 1.0, TrainConfig(epochs=60, batch_size=2, lr=0.02,
                                                                           lr_final=0.002), rng)
    after = loss_and_grad(res.weights, x[:4], target[:4], 1.0, 1e-4)[0]
    assert after < 0.5 * before
    assert res.history[-1].cost_test < res.history[0].cost_test
    assert len(res.history) == 60 and 0.0 <= res.history[-1].accuracy_learn <= 100.0
