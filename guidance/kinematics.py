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

Every function takes a single vector ``(3,)`` (matrix ``(3, 3)``) or a batch
``(N, 3)`` (``(N, 3, 3)``) and broadcasts over leading axes. The public functions
check their input (shape, finiteness) and call the private kernels of the same
name with a leading underscore; the guidance and dynamics modules call the
kernels directly on arrays they have already checked. There is one implementation
of each formula.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guidance._validation import as_axis_index, as_matrix33, as_vector3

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


# --------------------------------------------------------------------------- kernels
def _cross(a: Array, b: Array) -> Array:
    """``a x b`` over the last axis, written out (``np.cross`` costs ~20 us of overhead per call)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _dot(a: Array, b: Array) -> Array:
    """``a . b`` over the last axis."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _tilde(v: Array) -> Array:
    out = np.zeros((*v.shape[:-1], 3, 3))
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    out[..., 0, 1] = -z
    out[..., 0, 2] = y
    out[..., 1, 0] = z
    out[..., 1, 2] = -x
    out[..., 2, 0] = -y
    out[..., 2, 1] = x
    return out


def _Mi(theta: Array, axis: int) -> Array:
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((*np.shape(theta), 3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = s
    out[..., j, i] = -s
    return out


def _mrp_to_dcm(sigma: Array) -> Array:
    s2 = np.einsum("...i,...i->...", sigma, sigma)[..., None, None]
    st = _tilde(sigma)
    st2 = st @ st
    return np.eye(3) + (8.0 * st2 - 4.0 * (1.0 - s2) * st) / (1.0 + s2) ** 2


def _dcm_to_ep(C: Array) -> Array:
    """Sheppard's method: divide by the largest of the four |b_i|, then b0 >= 0."""
    tr = np.trace(C, axis1=-2, axis2=-1)
    d = np.stack([tr, C[..., 0, 0], C[..., 1, 1], C[..., 2, 2]], axis=-1)
    sq = np.stack(
        [
            (1.0 + tr) / 4.0,
            (1.0 + 2.0 * C[..., 0, 0] - tr) / 4.0,
            (1.0 + 2.0 * C[..., 1, 1] - tr) / 4.0,
            (1.0 + 2.0 * C[..., 2, 2] - tr) / 4.0,
        ],
        axis=-1,
    )
    # Products b_i b_j, each times 4.
    p01 = C[..., 1, 2] - C[..., 2, 1]
    p02 = C[..., 2, 0] - C[..., 0, 2]
    p03 = C[..., 0, 1] - C[..., 1, 0]
    p23 = C[..., 1, 2] + C[..., 2, 1]
    p31 = C[..., 2, 0] + C[..., 0, 2]
    p12 = C[..., 0, 1] + C[..., 1, 0]
    k = np.argmax(d, axis=-1)
    bk = np.sqrt(np.maximum(np.take_along_axis(sq, k[..., None], axis=-1)[..., 0], 0.0))
    q4 = 4.0 * bk
    cand = [
        np.stack([bk, p01 / q4, p02 / q4, p03 / q4], axis=-1),
        np.stack([p01 / q4, bk, p12 / q4, p31 / q4], axis=-1),
        np.stack([p02 / q4, p12 / q4, bk, p23 / q4], axis=-1),
        np.stack([p03 / q4, p31 / q4, p23 / q4, bk], axis=-1),
    ]
    beta = np.choose(k[..., None], cand) if np.ndim(k) else cand[int(k)]
    return np.where(beta[..., :1] < 0.0, -beta, beta)


def _dcm_to_mrp(C: Array) -> Array:
    beta = _dcm_to_ep(C)
    return beta[..., 1:] / (1.0 + beta[..., :1])


def _prv_to_dcm(prv: Array) -> Array:
    phi = np.linalg.norm(prv, axis=-1)
    safe = np.where(phi > 0.0, phi, 1.0)
    e = prv / safe[..., None]
    c = np.cos(phi)[..., None, None]
    s = np.sin(phi)[..., None, None]
    eet = e[..., :, None] * e[..., None, :]
    return c * np.eye(3) + (1.0 - c) * eet - s * _tilde(e)


def _dcm_to_prv(C: Array) -> Array:
    beta = _dcm_to_ep(C)
    bv = beta[..., 1:]
    nb = np.linalg.norm(bv, axis=-1)
    phi = 2.0 * np.arctan2(nb, beta[..., 0])
    scale = np.where(nb > 0.0, phi / np.where(nb > 0.0, nb, 1.0), 0.0)
    return bv * scale[..., None]


def _mrp_shadow(sigma: Array) -> Array:
    s2 = _dot(sigma, sigma)[..., None]
    return np.where(s2 > 1.0, -sigma / np.where(s2 > 1.0, s2, 1.0), sigma)


def _compose_mrp(sigma_FB: Array, sigma_BN: Array) -> Array:
    """MRP of [FN] = [FB][BN] (Schaub and Junkins eq. 3.152), then |sigma| <= 1."""
    q1, q2 = np.broadcast_arrays(sigma_BN, sigma_FB)
    q1q1 = np.einsum("...i,...i->...", q1, q1)
    den = 1.0 + q1q1 * np.einsum("...i,...i->...", q2, q2) - 2.0 * np.einsum("...i,...i->...", q1, q2)
    switch = (np.abs(den) < _COMPOSE_SWITCH) & (q1q1 > 0.0)
    if np.any(switch):
        q1 = np.where(switch[..., None], -q1 / np.where(switch, q1q1, 1.0)[..., None], q1)
        q1q1 = np.einsum("...i,...i->...", q1, q1)
        den = 1.0 + q1q1 * np.einsum("...i,...i->...", q2, q2) - 2.0 * np.einsum("...i,...i->...", q1, q2)
    q2q2 = np.einsum("...i,...i->...", q2, q2)
    num = (1.0 - q1q1)[..., None] * q2 + (1.0 - q2q2)[..., None] * q1 - 2.0 * _cross(q2, q1)
    return _mrp_shadow(num / den[..., None])


def _relative_mrp(sigma_BN: Array, sigma_RN: Array) -> Array:
    """MRP of [BR] = [BN][NR]; sigma_NR = -sigma_RN."""
    return _compose_mrp(sigma_BN, -sigma_RN)


def _mrp_b_matrix(sigma: Array) -> Array:
    s2 = np.einsum("...i,...i->...", sigma, sigma)[..., None, None]
    return (1.0 - s2) * np.eye(3) + 2.0 * _tilde(sigma) + 2.0 * sigma[..., :, None] * sigma[..., None, :]


def _mrp_rate(sigma: Array, omega: Array) -> Array:
    """d(sigma)/dt = 1/4 [B(sigma)] omega, written without forming [B]."""
    s2 = _dot(sigma, sigma)[..., None]
    sw = _dot(sigma, omega)[..., None]
    return 0.25 * ((1.0 - s2) * omega + 2.0 * _cross(sigma, omega) + 2.0 * sw * sigma)


def _mrp_principal_angle(sigma: Array) -> Array:
    return 4.0 * np.arctan(np.linalg.norm(sigma, axis=-1))


# ---------------------------------------------------------------------- public API
def tilde(v: ArrayLike) -> Array:
    """Cross-product matrix ``[v~]`` with ``[v~] w = v x w``; ``(..., 3) -> (..., 3, 3)``."""
    return _tilde(as_vector3(v, "v"))


def Mi(theta: ArrayLike, axis: int) -> Array:
    """Principal-axis rotation DCM by ``theta`` [rad] about body axis ``axis`` in {0, 1, 2}.

    ``theta`` may be a scalar (returns ``(3, 3)``) or an array of shape ``(N,)``
    (returns ``(N, 3, 3)``).
    """
    th = np.asarray(theta, dtype=np.float64)
    if th.ndim > 1 or not np.all(np.isfinite(th)):
        raise ValueError(f"theta must be a finite scalar or 1-D array [rad], got {theta!r}.")
    return _Mi(th, as_axis_index(axis, "axis"))


def mrp_to_dcm(sigma: ArrayLike) -> Array:
    """DCM ``[BN]`` of the MRP ``sigma_BN``; ``(..., 3) -> (..., 3, 3)``."""
    return _mrp_to_dcm(as_vector3(sigma, "sigma"))


def dcm_to_mrp(C: ArrayLike) -> Array:
    """MRP (|sigma| <= 1) of the DCM ``C``; ``(..., 3, 3) -> (..., 3)``."""
    return _dcm_to_mrp(as_matrix33(C, "C"))


def dcm_to_ep(C: ArrayLike) -> Array:
    """Euler parameters ``(b0, b1, b2, b3)``, ``b0 >= 0``, of the DCM ``C`` (Sheppard's method)."""
    return _dcm_to_ep(as_matrix33(C, "C"))


def prv_to_dcm(prv: ArrayLike) -> Array:
    """DCM of the principal rotation vector ``prv = Phi e_hat`` [rad]."""
    return _prv_to_dcm(as_vector3(prv, "prv"))


def dcm_to_prv(C: ArrayLike) -> Array:
    """Principal rotation vector ``Phi e_hat`` [rad], ``Phi`` in [0, pi], of the DCM ``C``."""
    return _dcm_to_prv(as_matrix33(C, "C"))


def mrp_shadow(sigma: ArrayLike) -> Array:
    """Map an MRP to the set with ``|sigma| <= 1`` (``-sigma/|sigma|^2`` where ``|sigma| > 1``)."""
    return _mrp_shadow(as_vector3(sigma, "sigma"))


def compose_mrp(sigma_FB: ArrayLike, sigma_BN: ArrayLike) -> Array:
    """MRP ``sigma_FN`` of the successive rotation ``[FN] = [FB][BN]``, with ``|sigma_FN| <= 1``."""
    return _compose_mrp(as_vector3(sigma_FB, "sigma_FB"), as_vector3(sigma_BN, "sigma_BN"))


def relative_mrp(sigma_BN: ArrayLike, sigma_RN: ArrayLike) -> Array:
    """MRP ``sigma_BR`` of ``[BR] = [BN][RN]^T``, with ``|sigma_BR| <= 1``."""
    return _relative_mrp(as_vector3(sigma_BN, "sigma_BN"), as_vector3(sigma_RN, "sigma_RN"))


def mrp_b_matrix(sigma: ArrayLike) -> Array:
    """MRP kinematic matrix ``[B(sigma)] = (1 - |sigma|^2) I + 2 [sigma~] + 2 sigma sigma^T``.

    ``d(sigma_BN)/dt = 1/4 [B(sigma_BN)] omega_BN_B``.
    """
    return _mrp_b_matrix(as_vector3(sigma, "sigma"))


def mrp_rate(sigma: ArrayLike, omega: ArrayLike) -> Array:
    """MRP rate ``d(sigma_BN)/dt`` [1/s] for the body rate ``omega_BN_B`` [rad/s]."""
    return _mrp_rate(as_vector3(sigma, "sigma"), as_vector3(omega, "omega"))


def mrp_principal_angle(sigma: ArrayLike) -> Array:
    """Principal rotation angle ``Phi = 4 atan(|sigma|)`` [rad] of an MRP."""
    return _mrp_principal_angle(as_vector3(sigma, "sigma"))
