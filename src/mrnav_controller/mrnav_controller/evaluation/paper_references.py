"""The paper's reference paths, Eqs. 14 to 18 (Kanoon et al. 2023), sampled as the paper does.

Pure numpy. Each equation is a polynomial y(x) in centimetres; the paper samples x uniformly at
T = 0.1 s (Eq. 14: 0.50..5.90 m, 530 samples; Eq. 15: 0.90..3.72 m, 282; Eq. 16: 2.10..5.60 m,
350; Eq. 17: 0..3.50 m, 350; Eq. 18: 0..4.00 m, 400). Eq. 15 as printed does not reach MR2's goal
(3.72, 4.73) m: y(3.72 m) is about 0.42 m; it is used as printed. The controllers never see these
paths in training: they are the held-out test of the benchmark and of the shipped model's tests.
"""
from __future__ import annotations

import numpy as np

# name: (coefficients in cm, highest power first, x from [cm], x to [cm], samples, paper's numbers)
EQUATIONS = {
    "Eq. 14 (MR1)": ([7.371e-13, -1.448e-9, 1.087e-6, -0.0003921, 0.07047, -6.52, 676], 50, 590, 530,
                     "Table 4 MR1: 1.72 / 4.201 cm / 0.028 rad"),
    "Eq. 15 (MR2)": ([-1.373e-9, 1.283e-6, -0.0004499, 0.07397, -6.569, 621], 90, 372, 282,
                     "Table 4 MR2: 3.6 / 2 cm / 0.093 rad"),
    "Eq. 16 (MR3)": ([2.637e-6, -0.00352, 1.127, 497.6], 210, 560, 350,
                     "Table 4 MR3: 2.3 / 2 cm / 0.034 rad"),
    "Eq. 17": ([0.001608, -0.8315, 280.9], 0, 350, 350,
               "Table 5: CNNTT 4 / 2.5 cm; paper 0.98 / 1.97 cm"),
    "Eq. 18": ([2.153e-10, -2.067e-7, 7.205e-5, -0.01232, 2.098, 5.381], 0, 400, 400,
               "Table 6: MIMO-PID-MENN 6 / 3.1 cm; paper 4 / 1.84 cm"),
}


def reference(name: str) -> np.ndarray:
    """The samples of equation ``name`` (a key of :data:`EQUATIONS`) as (K, 2) positions [m], one per T."""
    coeffs, x0, x1, n, _ = EQUATIONS[name]
    x = np.linspace(x0, x1, n)
    return np.column_stack([x, np.polyval(coeffs, x)]) / 100.0
