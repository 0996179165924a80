"""Mixed one-spacecraft (3,) and batch (N, 3) arguments: every public function either broadcasts, row for row as
separate calls would give, or refuses with a ValueError; none reads past an array (run these under
NUMBA_BOUNDSCHECK=1 too: `make test` does)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from attitude_gym.envs.dynamics import propagate
from attitude_gym.envs.orbit import kepler_propagate
from attitude_gym.guidance import AttRefMsg, OpNavPoint, OrbitAxisSpin, attitude_tracking_error, hill_point, velocity_point
from attitude_gym.guidance.kinematics import compose_mrp, mrp_rate, relative_mrp

MU = 3.986004418e14
INERTIA = np.diag([10.0, 9.0, 7.0])


def _states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    r = rng.normal(size=(n, 3))
    r *= 7e6 / np.linalg.norm(r, axis=1, keepdims=True)
    v = np.cross(rng.normal(size=(n, 3)), r)
    v *= 7.5e3 / np.linalg.norm(v, axis=1, keepdims=True)
    return r, v


def _pick(a: np.ndarray, batched: bool) -> np.ndarray:
    """The batch, or its first row alone (a single spacecraft's (3,) argument)."""
    return a if batched else a[0]


def _row(a: np.ndarray, i: int) -> np.ndarray:
    return a[i] if a.ndim == 2 else a


@given(n=st.integers(1, 5), batched=st.tuples(st.booleans(), st.booleans(), st.booleans()), seed=st.integers(0, 2**32 - 1))
@pytest.mark.parametrize("frame", ["hill", "velocity"])
def test_orbit_frames_broadcast_the_body_state_row_for_row(frame, n, batched, seed):
    rng = np.random.default_rng(seed)
    r, v = _states(rng, n)
    r_P, v_P = rng.normal(size=(n, 3)) * 1e3, rng.normal(size=(n, 3))
    sc, rp, vp = (_pick(x, b) for x, b in zip((r, r_P, v_P), batched, strict=True))
    vs = _pick(v, batched[0])

    def call(*args, **kw):
        return hill_point(*args, **kw) if frame == "hill" else velocity_point(args[0], args[1], MU, **kw)

    out = call(sc, vs, r_PN_N=rp, v_PN_N=vp)
    m = n if any(batched) else None
    assert out.sigma_RN.shape == ((m, 3) if m else (3,))
    for i in range(m or 1):
        one = call(_row(sc, i), _row(vs, i), r_PN_N=_row(rp, i), v_PN_N=_row(vp, i))
        for name in ("sigma_RN", "omega_RN_N", "domega_RN_N"):
            got = getattr(out, name)
            np.testing.assert_array_equal(got[i] if m else got, getattr(one, name))


def test_the_reported_out_of_bounds_case_gives_the_per_row_answer():
    big = np.array([[0, 7.5e3, 0], [0, 0, 7.5e3], [0, -7.5e3, 0], [0, 5e3, 5e3]], dtype=float)
    out = hill_point([7e6, 0, 0], big[0], r_PN_N=np.zeros((4, 3)))
    np.testing.assert_array_equal(out.sigma_RN, np.zeros((4, 3)))
    batch_v = hill_point([7e6, 0, 0], [0, 7.5e3, 0], v_PN_N=np.array([[0, 0, 0], [0, 1e3, 1e3], [0, -1e3, 2e3]], dtype=float))
    assert batch_v.sigma_RN.shape == (3, 3) and not np.allclose(batch_v.sigma_RN[1], batch_v.sigma_RN[0])


@pytest.mark.parametrize("fn", [hill_point, lambda *a, **k: velocity_point(a[0], a[1], MU, **k)], ids=["hill", "velocity"])
def test_orbit_frames_refuse_unequal_batches_and_unequal_states(fn):
    r, v = _states(np.random.default_rng(0), 3)
    with pytest.raises(ValueError, match="batch sizes differ"):
        fn(r, v, r_PN_N=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="batch sizes differ"):
        fn(r[0], v[0], r_PN_N=np.zeros((2, 3)), v_PN_N=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="must match"):
        fn(r, v[0])


@given(n=st.integers(1, 5), ref_batched=st.booleans(), seed=st.integers(0, 2**32 - 1))
def test_tracking_error_broadcasts_one_reference_over_a_batch(n, ref_batched, seed):
    rng = np.random.default_rng(seed)
    sigma, omega = rng.uniform(-0.5, 0.5, (n, 3)), rng.normal(0, 0.01, (n, 3))
    ref_fields = rng.uniform(-0.5, 0.5, (n, 3)), rng.normal(0, 0.01, (n, 3)), rng.normal(0, 1e-4, (n, 3))
    ref = AttRefMsg(*(_pick(f, ref_batched) for f in ref_fields))
    out = attitude_tracking_error(sigma, omega, ref)
    for i in range(n):
        one = attitude_tracking_error(sigma[i], omega[i], AttRefMsg(*(_row(_pick(f, ref_batched), i) for f in ref_fields)))
        for name in ("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"):
            np.testing.assert_array_equal(getattr(out, name)[i], getattr(one, name))
    if n > 1:
        with pytest.raises(ValueError, match="one reference per spacecraft"):
            attitude_tracking_error(sigma[0], omega[0], AttRefMsg(*ref_fields))


@given(n=st.integers(1, 5), batched=st.tuples(st.booleans(), st.booleans()), seed=st.integers(0, 2**32 - 1))
def test_binary_kinematics_broadcast_row_for_row(n, batched, seed):
    rng = np.random.default_rng(seed)
    a, b = (_pick(rng.uniform(-0.8, 0.8, (n, 3)), f) for f in batched)
    for fn in (compose_mrp, relative_mrp, mrp_rate):
        out = fn(a, b)
        for i in range(n if any(batched) else 1):
            np.testing.assert_array_equal(out[i] if out.ndim == 2 else out, fn(_row(a, i), _row(b, i)))


@given(n=st.integers(2, 5), seed=st.integers(0, 2**32 - 1))
def test_opnav_and_orbit_axis_spin_keep_their_batch(n, seed):
    rng = np.random.default_rng(seed)
    nav = OpNavPoint([0, 0, 1], omega_RN_B=(0.0, 0.0, 0.01))
    h, w = rng.normal(size=(n, 3)), rng.normal(0, 0.01, (n, 3))
    out = nav.update(h, w)
    for i in range(n):
        one = OpNavPoint([0, 0, 1], omega_RN_B=(0.0, 0.0, 0.01)).update(h[i], w[i])
        np.testing.assert_array_equal(out.sigma_BR[i], one.sigma_BR)
    with pytest.raises(ValueError, match="must match"):
        nav.update(h, w[0])
    r, v = _states(rng, n)
    spin, sigma = OrbitAxisSpin(0, 2, 0.01), rng.uniform(-0.5, 0.5, (n, 3))
    spin.reset(sigma, hill_point(r, v))
    ref = spin.update(hill_point(r, v), 1.0)
    for i in range(n):
        one = OrbitAxisSpin(0, 2, 0.01)
        one.reset(sigma[i], hill_point(r[i], v[i]))
        np.testing.assert_array_equal(ref.sigma_RN[i], one.update(hill_point(r[i], v[i]), 1.0).sigma_RN)


@given(n=st.integers(2, 4), seed=st.integers(0, 2**32 - 1))
def test_propagators_refuse_mixed_states_and_take_per_spacecraft_torques(n, seed):
    rng = np.random.default_rng(seed)
    sigma, omega = rng.uniform(-0.5, 0.5, (n, 3)), rng.normal(0, 0.01, (n, 3))
    torque = rng.normal(0, 0.01, (n, 3))
    s_out, w_out = propagate(sigma, omega, torque, INERTIA, 1.0, 0.1)
    for i in range(n):
        s1, w1 = propagate(sigma[i], omega[i], torque[i], INERTIA, 1.0, 0.1)
        np.testing.assert_allclose(s_out[i], s1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(w_out[i], w1, rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        propagate(sigma, omega[0], torque, INERTIA, 1.0, 0.1)
    with pytest.raises(ValueError):
        propagate(sigma, omega, torque[: n - 1], INERTIA, 1.0, 0.1)
    r, v = _states(rng, n)
    with pytest.raises(ValueError, match="must match"):
        kepler_propagate(r, v[0], MU, 10.0)
