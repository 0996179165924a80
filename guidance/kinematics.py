"""Rigid-body kinematics in the conventions of Schaub and Junkins.

Conventions (Schaub and Junkins, *Analytical Mechanics of Space Systems*, 3rd ed.):

* A direction cosine matrix ``[BN]`` is passive: it maps N-frame components of a
  vector into B-frame components, ``v_B = [BN] v_N``. Rows of ``[BN]`` are the
  B-frame base vectors written in N components.
* Modified Rodrigues parameters (MRPs) ``sigma = tan(Phi/4) e_hat`` for a principal
  rotation of angle ``Phi`` [rad] about ``e_hat``. Every function that returns an
  MRP returns the set with ``|sigma| <= 1`` (``Phi`` in [0, pi]).
* A principal rotation vector (PRV) is ``Phi e_hat`` [rad], ``Phi`` in [0, pi].
* ``Mi(theta, i)`` is the principal-axis rotation by ``theta`` [rad] about axis
  ``i`` in {0, 1, 2}: ``M3(theta) = [[c, s, 0], [-s, c, 0], [0, 0, 1]]``.
* Euler parameters (quaternions) are scalar first, ``beta = (b0, b1, b2, b3)``
  with ``b0 >= 0``.

Every public function takes a single vector ``(3,)`` (matrix ``(3, 3)``) or a batch
``(N, 3)`` (``(N, 3, 3)``) and broadcasts over leading axes; it checks its input
(shape, finiteness) and runs a compiled batch kernel. The formulas live once, in
the per-spacecraft kernels of the same name with a leading underscore, which take
and return tuples (``guidance.compiler``): the guidance and dynamics kernels and the
envs' fused step call them directly.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.validation import as_axis_index, as_matrix33, as_vector3

__all__ = [
    "Mi",
    "compose_mrp",
    "dcm_to_ep",
    "dcm_to_mrp",
    "dcm_to_prv",
    "mrp_b_matrix",
    "mrp_principal_angle",
    "mrp_rate",
    "mrp_shadow",
    "mrp_to_dcm",
    "prv_to_dcm",
    "relative_mrp",
    "tilde",
]

Array = NDArray[np.float64]

# Below this value of |1 + |q1|^2 |q2|^2 - 2 q1.q2| the MRP composition formula is
# evaluated with the shadow set of the first rotation (the composite rotation is
# then near 360 deg in that branch). Any value well above round-off works; this is
# the one Basilisk uses, so that both take the same branch.
_COMPOSE_SWITCH = 0.1


# ----------------------------------------------------------- vector and matrix algebra
@jit
def _vec(a):
    """A 3-tuple from anything indexable (an array row)."""
    return (a[0], a[1], a[2])


@jit
def _mat(A):
    """A matrix 3-tuple of row 3-tuples from anything indexable twice."""
    return ((A[0][0], A[0][1], A[0][2]), (A[1][0], A[1][1], A[1][2]), (A[2][0], A[2][1], A[2][2]))


@jit
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit
def _scale(k, a):
    return (k * a[0], k * a[1], k * a[2])


@jit
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit
def _norm(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jit
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit
def _matvec(M, v):
    """``M v``."""
    return (_dot(M[0], v), _dot(M[1], v), _dot(M[2], v))


@jit
def _matTvec(M, v):
    """``M^T v``."""
    return (
        M[0][0] * v[0] + M[1][0] * v[1] + M[2][0] * v[2],
        M[0][1] * v[0] + M[1][1] * v[1] + M[2][1] * v[2],
        M[0][2] * v[0] + M[1][2] * v[1] + M[2][2] * v[2],
    )


@jit
def _transpose(M):
    return ((M[0][0], M[1][0], M[2][0]), (M[0][1], M[1][1], M[2][1]), (M[0][2], M[1][2], M[2][2]))


@jit
def _matmul(A, B):
    """``A B``: row i of the product is ``B^T`` applied to row i of ``A``."""
    return (_matTvec(B, A[0]), _matTvec(B, A[1]), _matTvec(B, A[2]))


@jit
def _unit(axis):
    """Base vector ``axis`` in {0, 1, 2}."""
    if axis == 0:
        return (1.0, 0.0, 0.0)
    if axis == 1:
        return (0.0, 1.0, 0.0)
    return (0.0, 0.0, 1.0)


@jit
def _tilde(v):
    """Cross-product matrix ``[v~]``."""
    return ((0.0, -v[2], v[1]), (v[2], 0.0, -v[0]), (-v[1], v[0], 0.0))


# ------------------------------------------------------------------ attitude kernels
@jit
def _Mi(theta, axis):
    """Principal-axis rotation by ``theta`` [rad] about ``axis`` in {0, 1, 2}."""
    c, s = math.cos(theta), math.sin(theta)
    if axis == 0:
        return ((1.0, 0.0, 0.0), (0.0, c, s), (0.0, -s, c))
    if axis == 1:
        return ((c, 0.0, -s), (0.0, 1.0, 0.0), (s, 0.0, c))
    return ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))


@jit
def _mrp_to_dcm(s):
    """``[BN] = I + (8 [s~]^2 - 4 (1 - s^2) [s~]) / (1 + s^2)^2``, with ``[s~]^2 = s s^T - s^2 I``."""
    s2 = _dot(s, s)
    d = (1.0 + s2) * (1.0 + s2)
    a = 8.0 / d
    b = 4.0 * (1.0 - s2) / d
    x, y, z = s[0], s[1], s[2]
    return (
        (1.0 + a * (x * x - s2), a * x * y + b * z, a * x * z - b * y),
        (a * y * x - b * z, 1.0 + a * (y * y - s2), a * y * z + b * x),
        (a * z * x + b * y, a * z * y - b * x, 1.0 + a * (z * z - s2)),
    )


@jit_inline
def _dcm_to_ep(C):
    """Sheppard's method: divide by the largest of the four ``|b_i|``, then ``b0 >= 0``."""
    tr = C[0][0] + C[1][1] + C[2][2]
    p01 = C[1][2] - C[2][1]
    p02 = C[2][0] - C[0][2]
    p03 = C[0][1] - C[1][0]
    p23 = C[1][2] + C[2][1]
    p31 = C[2][0] + C[0][2]
    p12 = C[0][1] + C[1][0]
    k, dk = 0, tr
    for i in range(3):
        if C[i][i] > dk:  # the first of equal largest values, as numpy's argmax
            k, dk = i + 1, C[i][i]
    if k == 0:
        bk = math.sqrt(max((1.0 + tr) / 4.0, 0.0))
        q4 = 4.0 * bk
        beta = (bk, p01 / q4, p02 / q4, p03 / q4)
    elif k == 1:
        bk = math.sqrt(max((1.0 + 2.0 * C[0][0] - tr) / 4.0, 0.0))
        q4 = 4.0 * bk
        beta = (p01 / q4, bk, p12 / q4, p31 / q4)
    elif k == 2:
        bk = math.sqrt(max((1.0 + 2.0 * C[1][1] - tr) / 4.0, 0.0))
        q4 = 4.0 * bk
        beta = (p02 / q4, p12 / q4, bk, p23 / q4)
    else:
        bk = math.sqrt(max((1.0 + 2.0 * C[2][2] - tr) / 4.0, 0.0))
        q4 = 4.0 * bk
        beta = (p03 / q4, p31 / q4, p23 / q4, bk)
    if beta[0] < 0.0:
        return (-beta[0], -beta[1], -beta[2], -beta[3])
    return beta


@jit_inline
def _dcm_to_mrp(C):
    b = _dcm_to_ep(C)
    d = 1.0 + b[0]
    return (b[1] / d, b[2] / d, b[3] / d)


@jit
def _prv_to_dcm(prv):
    """``c I + (1 - c) e e^T - s [e~]`` for ``prv = Phi e``."""
    phi = _norm(prv)
    e = _scale(1.0 / phi, prv) if phi > 0.0 else (0.0, 0.0, 0.0)
    c, s = math.cos(phi), math.sin(phi)
    k = 1.0 - c
    x, y, z = e[0], e[1], e[2]
    return (
        (c + k * x * x, k * x * y + s * z, k * x * z - s * y),
        (k * y * x - s * z, c + k * y * y, k * y * z + s * x),
        (k * z * x + s * y, k * z * y - s * x, c + k * z * z),
    )


@jit
def _dcm_to_prv(C):
    b = _dcm_to_ep(C)
    bv = (b[1], b[2], b[3])
    nb = _norm(bv)
    phi = 2.0 * math.atan2(nb, b[0])
    return _scale(phi / nb, bv) if nb > 0.0 else (0.0, 0.0, 0.0)


@jit
def _mrp_shadow(s):
    s2 = _dot(s, s)
    if s2 > 1.0:
        return (-s[0] / s2, -s[1] / s2, -s[2] / s2)
    return (s[0], s[1], s[2])


@jit_inline
def _compose_mrp(sigma_FB, sigma_BN):
    """MRP of [FN] = [FB][BN] (Schaub and Junkins eq. 3.152), then |sigma| <= 1."""
    q1, q2 = _vec(sigma_BN), _vec(sigma_FB)
    q1q1 = _dot(q1, q1)
    q2q2 = _dot(q2, q2)
    den = 1.0 + q1q1 * q2q2 - 2.0 * _dot(q1, q2)
    if abs(den) < _COMPOSE_SWITCH and q1q1 > 0.0:
        q1 = _scale(-1.0 / q1q1, q1)
        q1q1 = _dot(q1, q1)
        den = 1.0 + q1q1 * q2q2 - 2.0 * _dot(q1, q2)
    c = _cross(q2, q1)
    a, b = 1.0 - q1q1, 1.0 - q2q2
    return _mrp_shadow(
        (
            (a * q2[0] + b * q1[0] - 2.0 * c[0]) / den,
            (a * q2[1] + b * q1[1] - 2.0 * c[1]) / den,
            (a * q2[2] + b * q1[2] - 2.0 * c[2]) / den,
        )
    )


@jit_inline
def _relative_mrp(sigma_BN, sigma_RN):
    """MRP of [BR] = [BN][NR]; sigma_NR = -sigma_RN."""
    return _compose_mrp(sigma_BN, (-sigma_RN[0], -sigma_RN[1], -sigma_RN[2]))


@jit
def _mrp_b_matrix(s):
    """``[B(s)] = (1 - s^2) I + 2 [s~] + 2 s s^T``."""
    a = 1.0 - _dot(s, s)
    x, y, z = s[0], s[1], s[2]
    return (
        (a + 2.0 * x * x, 2.0 * (x * y - z), 2.0 * (x * z + y)),
        (2.0 * (y * x + z), a + 2.0 * y * y, 2.0 * (y * z - x)),
        (2.0 * (z * x - y), 2.0 * (z * y + x), a + 2.0 * z * z),
    )


@jit
def _mrp_rate(s, w):
    """d(sigma)/dt = 1/4 [B(sigma)] omega, written without forming [B]."""
    a = 1.0 - _dot(s, s)
    sw2 = 2.0 * _dot(s, w)
    c = _cross(s, w)
    return (
        0.25 * (a * w[0] + 2.0 * c[0] + sw2 * s[0]),
        0.25 * (a * w[1] + 2.0 * c[1] + sw2 * s[1]),
        0.25 * (a * w[2] + 2.0 * c[2] + sw2 * s[2]),
    )


@jit
def _mrp_principal_angle(s):
    return 4.0 * math.atan(_norm(s))


# --------------------------------------------------------------------- batch kernels
@jit
def _put(out, v):
    out[0], out[1], out[2] = v[0], v[1], v[2]


@jit
def _put_matrix(out, M):
    for i in range(3):
        _put(out[i], M[i])


@jit
def _batch_vec_to_mat(kind, a, out):
    for n in range(a.shape[0]):
        v = _vec(a[n])
        if kind == 0:
            _put_matrix(out[n], _mrp_to_dcm(v))
        elif kind == 1:
            _put_matrix(out[n], _prv_to_dcm(v))
        elif kind == 2:
            _put_matrix(out[n], _tilde(v))
        else:
            _put_matrix(out[n], _mrp_b_matrix(v))


@jit
def _batch_mat_to_vec(kind, C, out):
    for n in range(C.shape[0]):
        M = _mat(C[n])
        if kind == 0:
            _put(out[n], _dcm_to_mrp(M))
        elif kind == 1:
            _put(out[n], _dcm_to_prv(M))
        else:
            b = _dcm_to_ep(M)
            out[n, 0], out[n, 1], out[n, 2], out[n, 3] = b[0], b[1], b[2], b[3]


@jit
def _batch_vec_to_vec(kind, a, b, out):
    for n in range(a.shape[0]):
        u, v = _vec(a[n]), _vec(b[n])
        if kind == 0:
            _put(out[n], _mrp_shadow(u))
        elif kind == 1:
            _put(out[n], _compose_mrp(u, v))
        elif kind == 2:
            _put(out[n], _relative_mrp(u, v))
        elif kind == 3:
            _put(out[n], _mrp_rate(u, v))
        else:
            out[n, 0] = _mrp_principal_angle(u)


@jit
def _batch_Mi(theta, axis, out):
    for n in range(theta.shape[0]):
        _put_matrix(out[n], _Mi(theta[n], axis))


def _rows(*vectors: Array) -> tuple[tuple[int, ...], list[Array]]:
    """Broadcast ``(..., 3)`` arrays over their leading axes: the common leading shape and C-ordered ``(M, 3)`` batches."""
    lead = np.broadcast_shapes(*(a.shape[:-1] for a in vectors))
    return lead, [np.ascontiguousarray(np.broadcast_to(a, (*lead, 3)).reshape(-1, 3)) for a in vectors]


def _vec_to_mat(kind: int, v: Array) -> Array:
    lead, (a,) = _rows(v)
    out = np.empty((a.shape[0], 3, 3))
    _batch_vec_to_mat(kind, a, out)
    return out.reshape((*lead, 3, 3))


def _mat_to_vec(kind: int, C: Array, size: int = 3) -> Array:
    lead = C.shape[:-2]
    flat = np.ascontiguousarray(C.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], size))
    _batch_mat_to_vec(kind, flat, out)
    return out.reshape((*lead, size))


def _vec_to_vec(kind: int, a: Array, b: Array | None = None) -> Array:
    lead, flat = _rows(a, a if b is None else b)
    out = np.empty((flat[0].shape[0], 3))
    _batch_vec_to_vec(kind, flat[0], flat[1], out)
    return out.reshape((*lead, 3)) if kind != 4 else out[:, 0].reshape(lead)


# ---------------------------------------------------------------------- public API
def tilde(v: ArrayLike) -> Array:
    """Cross-product matrix ``[v~]`` with ``[v~] w = v x w``; ``(..., 3) -> (..., 3, 3)``."""
    return _vec_to_mat(2, as_vector3(v, "v"))


def Mi(theta: ArrayLike, axis: int) -> Array:
    """Principal-axis rotation DCM by ``theta`` [rad] about body axis ``axis`` in {0, 1, 2}.

    ``theta`` may be a scalar (returns ``(3, 3)``) or an array of shape ``(N,)``
    (returns ``(N, 3, 3)``).
    """
    th = np.asarray(theta, dtype=np.float64)
    if th.ndim > 1 or not np.all(np.isfinite(th)):
        raise ValueError(f"theta must be a finite scalar or 1-D array [rad], got {theta!r}.")
    flat = np.ascontiguousarray(th.reshape(-1))
    out = np.empty((flat.shape[0], 3, 3))
    _batch_Mi(flat, as_axis_index(axis, "axis"), out)
    return out.reshape((*th.shape, 3, 3))


def mrp_to_dcm(sigma: ArrayLike) -> Array:
    """DCM ``[BN]`` of the MRP ``sigma_BN``; ``(..., 3) -> (..., 3, 3)``."""
    return _vec_to_mat(0, as_vector3(sigma, "sigma"))


def dcm_to_mrp(C: ArrayLike) -> Array:
    """MRP (|sigma| <= 1) of the DCM ``C``; ``(..., 3, 3) -> (..., 3)``."""
    return _mat_to_vec(0, as_matrix33(C, "C"))


def dcm_to_ep(C: ArrayLike) -> Array:
    """Euler parameters ``(b0, b1, b2, b3)``, ``b0 >= 0``, of the DCM ``C`` (Sheppard's method)."""
    return _mat_to_vec(2, as_matrix33(C, "C"), size=4)


def prv_to_dcm(prv: ArrayLike) -> Array:
    """DCM of the principal rotation vector ``prv = Phi e_hat`` [rad]."""
    return _vec_to_mat(1, as_vector3(prv, "prv"))


def dcm_to_prv(C: ArrayLike) -> Array:
    """Principal rotation vector ``Phi e_hat`` [rad], ``Phi`` in [0, pi], of the DCM ``C``."""
    return _mat_to_vec(1, as_matrix33(C, "C"))


def mrp_shadow(sigma: ArrayLike) -> Array:
    """Map an MRP to the set with ``|sigma| <= 1`` (``-sigma/|sigma|^2`` where ``|sigma| > 1``)."""
    return _vec_to_vec(0, as_vector3(sigma, "sigma"))


def compose_mrp(sigma_FB: ArrayLike, sigma_BN: ArrayLike) -> Array:
    """MRP ``sigma_FN`` of the successive rotation ``[FN] = [FB][BN]``, with ``|sigma_FN| <= 1``."""
    return _vec_to_vec(1, as_vector3(sigma_FB, "sigma_FB"), as_vector3(sigma_BN, "sigma_BN"))


def relative_mrp(sigma_BN: ArrayLike, sigma_RN: ArrayLike) -> Array:
    """MRP ``sigma_BR`` of ``[BR] = [BN][RN]^T``, with ``|sigma_BR| <= 1``."""
    return _vec_to_vec(2, as_vector3(sigma_BN, "sigma_BN"), as_vector3(sigma_RN, "sigma_RN"))


def mrp_b_matrix(sigma: ArrayLike) -> Array:
    """MRP kinematic matrix ``[B(sigma)] = (1 - |sigma|^2) I + 2 [sigma~] + 2 sigma sigma^T``.

    ``d(sigma_BN)/dt = 1/4 [B(sigma_BN)] omega_BN_B``.
    """
    return _vec_to_mat(3, as_vector3(sigma, "sigma"))


def mrp_rate(sigma: ArrayLike, omega: ArrayLike) -> Array:
    """MRP rate ``d(sigma_BN)/dt`` [1/s] for the body rate ``omega_BN_B`` [rad/s]."""
    return _vec_to_vec(3, as_vector3(sigma, "sigma"), as_vector3(omega, "omega"))


def mrp_principal_angle(sigma: ArrayLike) -> Array:
    """Principal rotation angle ``Phi = 4 atan(|sigma|)`` [rad] of an MRP."""
    return _vec_to_vec(4, as_vector3(sigma, "sigma"))
