"""Kernel-based motion representation (thesis 6.6): smoothing with Gaussian kernels.

K Gaussian kernels are spread evenly over the samples (centres c_k at equal steps h of the
sample index, standard deviation sigma = 0.8 h) and normalised to sum to one at every sample,
as the kernels of dynamic movement primitives are:

    Phi[i, k] = g_k(i) / sum_j g_j(i),   g_k(i) = exp(-(i - c_k)^2 / (2 sigma^2)).

The weights of each axis solve the regularised least-squares problem
min_w |Phi w - y|^2 + lambda |w|^2 and the smoothed motion is Phi w. Fewer kernels smooth more;
0 kernels leave the motion unchanged (the setting of the thesis' table 7.2 next to 20).

Conditioning: plain Gaussians 1.6 steps wide (the first version) have a Gram matrix with a
condition number of 1e8-1e10, and the fit paid for it with weights of +-5-8 m cancelling each
other on a motion a few decimetres wide. The normalised kernels reproduce a constant exactly,
their Gram matrix has a condition number of ~2e2 at 0.8 steps, and each weight is close to the
motion's value near its kernel's centre: weights on the scale of the data, in metres.
lambda is a fixed share (1e-6) of the Gram diagonal, so it scales with the data.

Orientation is not smoothed through Euler angles, as the thesis did (6.7): roll-pitch-yaw wrap
at +-180 deg and, for a bottle tilted past 90 deg about a horizontal axis, flip at the pitch
singularity, so a fit through them would tear the motion apart. Instead the quaternions are
made sign-continuous (q and -q are the same rotation; neighbours get a positive dot product),
each of the four components is fitted like a position axis, and the result is renormalised to
unit length: a continuous representation, valid for any amount of rotation.

Notation: n samples, K kernels; ``weights_`` (K, 7) in the column order x, y, z, qx, qy, qz, qw.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..geometry.transforms import Array, align_quaternion_signs
from .motion import Motion

__all__ = ['KernelBasis', 'SmoothingResult', 'kernel_basis', 'fit_weights', 'smooth']


@dataclass(frozen=True)
class KernelBasis:
    """Gaussian kernels over sample indices: ``values`` (n, K), ``centers`` (K,), ``width``."""

    values: Array
    centers: Array
    width: float


def kernel_basis(n: int, kernels: int, width_factor: float = 0.8) -> KernelBasis:
    """K normalised Gaussians evenly over indices 0..n-1; width = spacing x ``width_factor``;
    every row of ``values`` sums to one."""
    if kernels < 1:
        raise ValueError(f'kernels must be >= 1 for a basis, got {kernels}')
    if n < 2:
        raise ValueError(f'a motion of {n} poses cannot be smoothed')
    centers = np.linspace(0.0, n - 1.0, kernels)
    spacing = (n - 1.0) / max(kernels - 1, 1)
    width = spacing * width_factor
    index = np.arange(n, dtype=float)
    values = np.exp(-0.5 * ((index[:, None] - centers[None, :]) / width) ** 2)
    return KernelBasis(values / values.sum(axis=1, keepdims=True), centers, width)


def fit_weights(basis: KernelBasis, y: Array, regularisation: float = 1e-6) -> Array:
    """Weights (K, d) minimising |Phi w - y|^2 + lambda |w|^2 for data y (n, d)."""
    Phi = basis.values
    gram = Phi.T @ Phi
    lam = regularisation * np.trace(gram) / gram.shape[0]
    return np.linalg.solve(gram + lam * np.eye(gram.shape[0]), Phi.T @ y)


@dataclass(frozen=True)
class SmoothingResult:
    """The smoothed motion, the kernel weights (K, 7) and the basis (thesis figs. 6.7, 6.8)."""

    motion: Motion
    weights_: Array | None
    basis: KernelBasis | None

    def kernel_curves(self, column: int) -> Array:
        """Each kernel's contribution (n, K) to one column (0-2 position, 3-6 quaternion);
        they sum to the smoothed column."""
        if self.basis is None or self.weights_ is None:
            raise ValueError('no kernels were used (0 kernels: the motion is unchanged)')
        return self.basis.values * self.weights_[:, column][None, :]


def smooth(motion: Motion, kernels: int, width_factor: float = 0.8,
           regularisation: float = 1e-6) -> SmoothingResult:
    """Smooth positions and orientations with ``kernels`` Gaussian kernels (0: unchanged)."""
    if not isinstance(kernels, (int, np.integer)) or kernels < 0:
        raise ValueError(f'kernels must be an integer >= 0, got {kernels!r}')
    if kernels == 0:
        return SmoothingResult(motion, None, None)
    if kernels > len(motion):
        raise ValueError(f'{kernels} kernels for a motion of {len(motion)} poses: at most '
                         f'one kernel per pose')
    basis = kernel_basis(len(motion), kernels, width_factor)
    q = align_quaternion_signs(motion.quaternion)
    y = np.hstack([motion.position, q])
    w = fit_weights(basis, y, regularisation)
    fitted = basis.values @ w
    quaternion = fitted[:, 3:] / np.linalg.norm(fitted[:, 3:], axis=1, keepdims=True)
    smoothed = replace(motion, position=fitted[:, :3], quaternion=quaternion)
    return SmoothingResult(smoothed, w, basis)
