"""Canonical system and Gaussian bases of a discrete DMP (thesis §4.1).

The phase x replaces time so that the DMP stays autonomous (thesis eq. 4.4):

    tau * dx/dt = -alpha_x * x,   x(0) = 1   ->   x(t) = exp(-alpha_x * t / tau)

(eq. 5.4 prints ``tau_x dx/dt = alpha_x x`` without the minus sign: a misprint, the
phase must decay from 1 towards 0.)

The bases are Gaussians in the phase (thesis eq. 4.2 text / eq. 5.3):

    psi_i(x) = exp(-h_i * (x - c_i)**2)

The thesis prints ``exp(h_i (x - c_i)^2)``; the width h_i > 0 must enter with a minus
sign, otherwise the "kernel" grows without bound away from its centre.
"""
from __future__ import annotations

import math

import numpy as np

#: Phase reached at t = tau with the default alpha_x (x(tau) = 1 %).
DEFAULT_X_END = 0.01


def default_alpha_x(x_end: float = DEFAULT_X_END) -> float:
    """alpha_x (-) such that the phase decays from 1 to ``x_end`` at t = tau (eq. 4.4)."""
    if not 0.0 < x_end < 1.0:
        raise ValueError(f"x_end must be in (0, 1), got {x_end!r}")
    return -math.log(x_end)


def phase(t: np.ndarray, tau: float, alpha_x: float) -> np.ndarray:
    """Closed-form solution of eq. 4.4: x(t) = exp(-alpha_x t / tau).

    t: time since the start of the movement (s); tau: temporal scale (s);
    alpha_x: phase decay constant (-).  Returns x (-) with the shape of t.
    """
    if not tau > 0.0:
        raise ValueError(f"tau must be > 0 s, got {tau!r}")
    return np.exp(-alpha_x * np.asarray(t, dtype=float) / tau)


def phase_step_factor(dt: float, tau: float, alpha_x: float) -> float:
    """Exact one-step decay factor of eq. 4.4: x_{k+1} = factor * x_k (dt, tau in s)."""
    return math.exp(-alpha_x * dt / tau)


class GaussianBasis:
    """Normalised Gaussian bases in the phase (thesis eq. 4.3, 5.3, 6.9).

    Centres c_i are spaced equally in *time* over [0, tau] (so they are spaced
    geometrically in x); widths are chosen so that neighbouring kernels cross at
    ``overlap`` of their peak: h_i = -4 ln(overlap) / (c_i - c_{i+1})**2.

    Parameters
    ----------
    n_bases: number of kernels k (>= 1).
    alpha_x: phase decay constant (-) of the canonical system.
    overlap: value (0 < overlap < 1) at which neighbouring kernels intersect.
    """

    def __init__(self, n_bases: int, alpha_x: float, overlap: float = 0.5):
        if int(n_bases) != n_bases or n_bases < 1:
            raise ValueError(f"n_bases must be an integer >= 1, got {n_bases!r}")
        if not alpha_x > 0.0:
            raise ValueError(f"alpha_x must be > 0, got {alpha_x!r}")
        if not 0.0 < overlap < 1.0:
            raise ValueError(f"overlap must be in (0, 1), got {overlap!r}")
        self.n_bases = int(n_bases)
        self.alpha_x = float(alpha_x)
        self.overlap = float(overlap)
        self.centers = np.exp(-self.alpha_x * np.linspace(0.0, 1.0, self.n_bases))
        if self.n_bases == 1:
            self.widths = np.array([1.0])
        else:
            d = -np.diff(self.centers)
            h = -4.0 * math.log(self.overlap) / d**2
            self.widths = np.append(h, h[-1])

    def activations(self, x: np.ndarray) -> np.ndarray:
        """psi_i(x) = exp(-h_i (x - c_i)^2); x (N,) -> (N, n_bases)."""
        x = np.asarray(x, dtype=float)[..., None]
        return np.exp(-self.widths * (x - self.centers) ** 2)

    def normalized(self, x: np.ndarray) -> np.ndarray:
        """psi_i / sum_j psi_j (the weighting of eq. 4.3); x (N,) -> (N, n_bases)."""
        psi = self.activations(x)
        s = psi.sum(axis=-1, keepdims=True)
        # Far outside [c_k, c_1] every kernel underflows; the floor keeps 0/0 out.
        return psi / np.maximum(s, 1e-300)
