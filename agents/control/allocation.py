"""L-infinity (minimax) allocation: the solution of ``A u = b`` of least ``max_i |u_i|``, exact, for wheel torques and momenta.

A wheel map must produce a body torque ``b`` (on ``k`` control axes) from ``n >= k`` wheels,
``A u = b`` with ``A`` the ``(k, n)`` matrix of the wheels' axes on the control axes. Basilisk's
``rwMotorTorque`` takes the minimum-norm solution ``u_mn = A^T (A A^T)^-1 b``; every solution is
``u = u_mn + N z`` with ``N`` an orthonormal basis of the null space of ``A`` (dimension
``d = n - k``: 1 for a 4-wheel pyramid). The minimum-norm solution never uses the null space, so a
wheel may be driven to its limit while another idles; the L-infinity (minimax) solution spreads the
load so that the most loaded wheel is as lightly loaded as possible (Markley, Reynolds, Liu and
Lebsock, "Maximum torque and momentum envelopes for reaction-wheel arrays", JGCD 33(5), 2010: it is
what reaches the array's whole torque or momentum envelope)::

    u_inf = argmin over z of max_i |u_mn,i + (N z)_i|           (a linear programme in (z, t))

Algorithms (both exact, no iteration, no scipy):

* ``d = 1`` (:func:`minimax_on_line`): ``u = u_mn + t n`` with ``w_i = |n_i|``, ``c_i = u_mn,i / n_i``,
  so ``max_i |u_i| = max_i w_i |t + c_i|`` (a wheel with ``n_i = 0`` is a constant floor ``|u_mn,i|``).
  A pair ``(i, j)`` bounds it below by ``h_ij = w_i w_j (c_i - c_j) / (w_i + w_j)`` at every ``t``
  (one of the two V's is at least that high), with equality at their crossing
  ``t_ij = -(w_i c_i + w_j c_j) / (w_i + w_j)``; the optimum is the pair of largest ``h_ij``. For the
  pyramid (every ``|n_i| = 1/2``, ``n = (1, -1, 1, -1) / 2``) this is the midrange:
  ``t* = -(max_i c_i + min_i c_i) / 2`` and ``max |u| = (max c - min c) / 4``. With a floor ``F``
  above that optimum every ``t`` with ``max_i w_i |t + c_i| <= F`` is optimal: the interval
  ``[max_i(-c_i - F / w_i), min_i(-c_i + F / w_i)]``, and the point of it nearest 0 is taken.
* ``d >= 2`` (:class:`MinimaxAllocation`): vertex enumeration of the LP. Its feasible set
  ``{(z, t): -t <= u_mn,i + (N z)_i <= t}`` is pointed (``N`` has full column rank), so the optimum is
  at a vertex, where ``d + 1`` linearly independent constraints are active: ``s_j (u_mn,j + N_j z) = t``
  for ``d + 1`` distinct wheels ``j`` with signs ``s_j`` (two constraints of one wheel are active
  together only at ``t = 0``, i.e. ``b = 0``). Each such system is a fixed linear map of ``b``
  (``u_mn`` is), so every candidate ``u_c = U_c b`` is precomputed as an ``(n, k)`` matrix and
  satisfies ``A u_c = b`` exactly; the allocation is the candidate of least ``max |u|``. The signs
  ``s`` and ``-s`` give the same ``z`` (``t`` changes sign), so ``s_0 = +1``: at most
  ``C(8, 6) 2^5 = 896`` candidates for 8 wheels on 3 axes (``envs.wheels.MAX_WHEELS``).

Ties (decision): where the optimum is not unique the solution of least 2-norm is taken, which for
``d = 1`` is exact (``u_mn`` is orthogonal to ``n``, so the least ``|t|``); for ``d >= 2`` it is the
least 2-norm among the optimal vertices and ``u_mn`` itself (a candidate too), within a relative
``TIE_TOLERANCE`` of the optimum: deterministic, and the optimum's value exactly. ``u_mn`` being a
candidate, ``max |u_inf| <= max |u_mn|`` always (to that tolerance).

:func:`momentum_distribution` applies the same optimum to the momentum: the wheel speeds of least
``max_i |Omega_i| / Omega_max,i`` that hold a given body-frame wheel momentum ``sum_i Js_i Omega_i g_i``.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TIE_TOLERANCE", "MinimaxAllocation", "minimax_on_line", "momentum_distribution", "null_space"]

Array = NDArray[np.float64]

#: candidates within this relative distance of the least ``max |u|`` count as optimal (then: least 2-norm)
TIE_TOLERANCE = 1e-12
#: a null-space component below this fraction of the largest is zero (the wheel is a floor of the line)
_ZERO_COMPONENT = 1e-12
#: vertex systems worse conditioned than this are not vertices
_MAX_CONDITION = 1e10
#: rows per chunk of the enumeration (bounds the (rows, candidates, n) temporary)
_CHUNK = 256


def _matrix(A: ArrayLike) -> Array:
    M = np.array(A, dtype=np.float64)
    if M.ndim != 2 or M.shape[0] < 1 or M.shape[1] < M.shape[0]:
        raise ValueError(f"A must have shape (k, n) with 1 <= k <= n (k equations, n unknowns), got shape {M.shape}.")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"A must be finite, got {M.tolist()}.")
    return M


def null_space(A: ArrayLike) -> Array:
    """An orthonormal basis of the null space of a full-row-rank ``(k, n)`` matrix, (n, n - k)."""
    M = _matrix(A)
    k = M.shape[0]
    _, s, vt = np.linalg.svd(M)
    if s[-1] <= s[0] / _MAX_CONDITION:
        raise ValueError(f"A (shape {M.shape}) must have full row rank {k}; its singular values are {s.tolist()}.")
    basis: Array = vt[k:].T.copy()
    return basis


def minimax_on_line(u0: ArrayLike, n: ArrayLike) -> Array:
    """The ``u0 + t n`` of least ``max_i |u_i|`` (ties: least ``|t|``), (..., n) for ``u0`` (..., n); module docstring."""
    a = np.asarray(u0, dtype=np.float64)
    v = np.asarray(n, dtype=np.float64)
    if v.ndim != 1 or a.shape[-1:] != v.shape or not np.all(np.isfinite(v)) or not np.any(v != 0.0):
        raise ValueError(f"n must be a nonzero finite (n,) vector matching u0's last axis; got shapes {a.shape} and {v.shape}.")
    flat = a.reshape(-1, v.shape[0])
    w_all = np.abs(v)
    on = w_all > _ZERO_COMPONENT * w_all.max()
    w, c = w_all[on], flat[:, on] / v[on]  # (m,), (M, m)
    floor = np.abs(flat[:, ~on]).max(axis=1) if np.any(~on) else np.zeros(flat.shape[0])
    # every pair's lower bound h_ij and its crossing t_ij; the optimum is the largest bound
    wi, wj = w[:, None], w[None, :]
    h = (wi * wj) * (c[:, :, None] - c[:, None, :]) / (wi + wj)  # (M, m, m); h_ii = 0
    t_pair = -(wi * c[:, :, None] + wj * c[:, None, :]) / (wi + wj)
    best = h.reshape(flat.shape[0], -1).argmax(axis=1)
    g_star = h.reshape(flat.shape[0], -1)[np.arange(flat.shape[0]), best]
    t = t_pair.reshape(flat.shape[0], -1)[np.arange(flat.shape[0]), best]
    # a floor above the optimum: every t with max w |t + c| <= floor is optimal; take the one nearest 0
    loose = floor > g_star
    if np.any(loose):
        F = floor[loose, None]
        lo = (-c[loose] - F / w).max(axis=1)
        hi = (-c[loose] + F / w).min(axis=1)
        t[loose] = np.clip(0.0, lo, np.maximum(lo, hi))
    out: Array = flat + t[:, None] * v
    return out.reshape(a.shape)


class MinimaxAllocation:
    """The exact L-infinity solution of ``A u = b`` for a fixed full-row-rank ``A`` (k, n), any null-space dimension.

    Args:
        A: the ``(k, n)`` matrix, ``1 <= k <= n``, of full row rank ``k``.

    Calling it with ``b`` (k,) or (M, k) returns ``u`` (n,) or (M, n) (module docstring: the
    minimum-norm solution when ``n = k``, :func:`minimax_on_line` when ``n = k + 1``, the vertex
    enumeration beyond).
    """

    def __init__(self, A: ArrayLike) -> None:
        self.A = _matrix(A)
        k, n = self.A.shape
        self.null = null_space(self.A)  # (n, d); also checks the rank
        self.min_norm = self.A.T @ np.linalg.inv(self.A @ self.A.T)  # (n, k): u_mn = min_norm @ b
        self.dimension = n - k
        self.candidates = self._vertex_maps() if self.dimension >= 2 else None  # (C, n, k)

    def _vertex_maps(self) -> Array:
        """``U_c`` (C, n, k) with ``u_c = U_c b`` for every vertex system, and ``U_0 = min_norm`` first."""
        n, d = self.null.shape
        maps = [self.min_norm]
        for rows in itertools.combinations(range(n), d + 1):
            r = list(rows)
            for tail in itertools.product((1.0, -1.0), repeat=d):
                s = np.array((1.0, *tail))
                Q = np.hstack([s[:, None] * self.null[r], -np.ones((d + 1, 1))])  # [s_j N_j, -1] (z, t) = -s_j u_mn,j
                if np.linalg.cond(Q) > _MAX_CONDITION:
                    continue
                L = np.linalg.solve(Q, -s[:, None] * self.min_norm[r])  # (d + 1, k): (z, t) per unit b
                maps.append(self.min_norm + self.null @ L[:d])
        return np.stack(maps)

    def __call__(self, b: ArrayLike) -> Array:
        """The minimax ``u`` (..., n) for ``b`` (..., k)."""
        rhs = np.asarray(b, dtype=np.float64)
        k = self.A.shape[0]
        if rhs.shape[-1:] != (k,):
            raise ValueError(f"b must have shape ({k},) or (..., {k}), got shape {rhs.shape}.")
        if not np.all(np.isfinite(rhs)):
            raise ValueError(f"b must be finite, got {rhs.tolist()}.")
        u_mn = rhs @ self.min_norm.T
        if self.dimension == 0:
            return u_mn
        if self.dimension == 1:
            return minimax_on_line(u_mn, self.null[:, 0])
        flat = rhs.reshape(-1, k)
        out = np.empty((flat.shape[0], self.A.shape[1]))
        assert self.candidates is not None
        for start in range(0, flat.shape[0], _CHUNK):
            rows = flat[start : start + _CHUNK]
            u = np.einsum("cnk,mk->mcn", self.candidates, rows)  # (m, C, n)
            peak = np.abs(u).max(axis=2)
            least = peak.min(axis=1, keepdims=True)
            optimal = peak <= least * (1.0 + TIE_TOLERANCE)
            pick = np.where(optimal, np.einsum("mcn,mcn->mc", u, u), np.inf).argmin(axis=1)
            out[start : start + rows.shape[0]] = u[np.arange(rows.shape[0]), pick]
        return out.reshape((*rhs.shape[:-1], self.A.shape[1]))

    def __repr__(self) -> str:
        k, n = self.A.shape
        return f"MinimaxAllocation(k={k}, n={n}, null_space={self.dimension})"


def momentum_distribution(axes: ArrayLike, inertia: ArrayLike, momentum_B: ArrayLike, max_speed: ArrayLike | None = None) -> Array:
    """Wheel speeds ``Omega`` [rad/s] of least ``max_i |Omega_i| / Omega_max,i`` that hold the momentum ``sum_i Js_i Omega_i g_i``.

    Args:
        axes: spin axes ``g_i`` (n, 3) in body components (unit vectors), spanning 3D.
        inertia: spin inertias ``Js`` [kg m^2], scalar or (n,).
        momentum_B: the body-frame wheel momentum ``sum_i Js_i Omega_i g_i`` [N m s], (..., 3).
        max_speed: speed limits ``Omega_max`` [rad/s], scalar or (n,); ``None``: equal limits (least ``max |Omega|``).

    Returns the speeds (..., n): the L-infinity distribution (Markley et al. 2010's momentum
    envelope) of the normalised speeds ``x_i = Omega_i / Omega_max,i`` with ``sum_i Js_i Omega_max,i g_i x_i = h``.
    """
    g = np.asarray(axes, dtype=np.float64)
    if g.ndim != 2 or g.shape[1] != 3:
        raise ValueError(f"axes must have shape (n, 3) (one spin axis per row), got shape {g.shape}.")
    n = g.shape[0]
    js = np.broadcast_to(np.asarray(inertia, dtype=np.float64), (n,))
    w_max = np.ones(n) if max_speed is None else np.broadcast_to(np.asarray(max_speed, dtype=np.float64), (n,))
    if np.any(js <= 0.0) or np.any(w_max <= 0.0):
        raise ValueError(f"inertia and max_speed must be > 0 for every wheel, got {js.tolist()} and {w_max.tolist()}.")
    x = MinimaxAllocation((g * (js * w_max)[:, None]).T)(momentum_B)
    speeds: Array = x * w_max
    return speeds
