"""The L-infinity (minimax) wheel allocation: exact against an LP reference, never worse than the minimum-norm map."""

import numpy as np
import pytest

from attitude_gym.agents.control.allocation import MinimaxAllocation, minimax_on_line, momentum_distribution, null_space
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES

optimize = pytest.importorskip("scipy.optimize")


def _linprog_minimax(A, b):
    """min t s.t. A u = b, -t <= u_i <= t, by scipy's HiGHS: the reference value of max |u| (solved for a unit b: HiGHS's
    tolerances are absolute)."""
    scale = float(np.linalg.norm(b))
    if scale == 0.0:
        return 0.0
    b = np.asarray(b) / scale
    k, n = A.shape
    cost = np.r_[np.zeros(n), 1.0]
    A_ub = np.block([[np.eye(n), -np.ones((n, 1))], [-np.eye(n), -np.ones((n, 1))]])
    res = optimize.linprog(
        cost, A_ub=A_ub, b_ub=np.zeros(2 * n), A_eq=np.c_[A, np.zeros(k)], b_eq=b, bounds=[(None, None)] * n + [(0, None)], method="highs"
    )
    assert res.status == 0
    return res.x[-1] * scale


def _min_norm(A, b):
    return A.T @ np.linalg.solve(A @ A.T, b)


@pytest.mark.parametrize("seed", range(6))
def test_minimax_is_exact_feasible_and_never_worse_than_min_norm(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(3, 9))
        k = int(rng.integers(1, min(3, n) + 1))
        A = rng.normal(size=(k, n))
        b = rng.normal(size=k) * 10.0 ** rng.uniform(-4, 1)
        u = MinimaxAllocation(A)(b)
        assert np.linalg.norm(A @ u - b) <= 1e-12 * np.linalg.norm(A, 2) * np.linalg.norm(u) + 1e-300
        assert np.abs(u).max() <= np.abs(_min_norm(A, b)).max() * (1.0 + 1e-12)
        assert np.abs(u).max() == pytest.approx(_linprog_minimax(A, b), rel=1e-8)


def test_batch_equals_one_by_one_and_zero_maps_to_zero():
    rng = np.random.default_rng(7)
    for n, k in ((4, 3), (6, 3), (8, 3), (5, 2)):
        alloc = MinimaxAllocation(rng.normal(size=(k, n)))
        B = rng.normal(size=(300, k))
        np.testing.assert_allclose(alloc(B), np.stack([alloc(b) for b in B]), rtol=0, atol=1e-13 * np.abs(B).max())
        np.testing.assert_array_equal(alloc(np.zeros(k)), np.zeros(n))


def test_the_pyramid_closed_form_is_the_midrange_of_the_null_line():
    """Every |n_i| = 1/2 on the default pyramid: t* = -(max c + min c) / 2 with c_i = u_mn,i / n_i."""
    A = -DEFAULT_WHEEL_AXES.T  # the body torque of motor torques u: -sum u_i g_i
    n = null_space(A)[:, 0]
    np.testing.assert_allclose(np.abs(n), 0.5, rtol=0, atol=1e-15)
    np.testing.assert_allclose(n * np.sign(n[0]), [0.5, -0.5, 0.5, -0.5], atol=1e-15)
    rng = np.random.default_rng(3)
    B = rng.normal(size=(500, 3))
    u_mn = B @ np.linalg.pinv(A).T
    c = u_mn / n
    t = -(c.max(axis=1) + c.min(axis=1)) / 2.0
    expected = u_mn + t[:, None] * n
    np.testing.assert_allclose(MinimaxAllocation(A)(B), expected, rtol=0, atol=1e-15 * np.abs(u_mn).max())
    np.testing.assert_allclose(np.abs(expected).max(axis=1), (c.max(axis=1) - c.min(axis=1)) / 4.0, rtol=1e-13)
    for b in B[:50]:
        assert np.abs(MinimaxAllocation(A)(b)).max() == pytest.approx(_linprog_minimax(A, b), rel=1e-9)


def test_line_with_a_wheel_off_the_null_space_takes_the_least_norm_optimum():
    """Axes x, y, (x + y)/sqrt 2, z: z is not in the null line, so its |u| is a floor; below it every t is optimal."""
    axes = np.array([[1.0, 0, 0], [0, 1.0, 0], [1.0, 1.0, 0] / np.sqrt(2.0), [0, 0, 1.0]])
    A = axes.T
    alloc = MinimaxAllocation(A)
    b = np.array([1e-3, -2e-3, 5.0])  # the z wheel carries 5, far above the others: min-norm is already optimal
    np.testing.assert_allclose(alloc(b), _min_norm(A, b), rtol=0, atol=1e-15)
    rng = np.random.default_rng(11)
    for b in rng.normal(size=(200, 3)):
        u = alloc(b)
        assert np.abs(u).max() == pytest.approx(_linprog_minimax(A, b), rel=1e-9)
        np.testing.assert_allclose(A @ u, b, rtol=0, atol=1e-13)
        # the least-norm optimum: no other optimal point of the line is nearer to u_mn
        n = null_space(A)[:, 0]
        t = float((u - _min_norm(A, b)) @ n)
        for step in (-1e-6, 1e-6):
            if abs(t + step) < abs(t):
                assert np.abs(u + step * n).max() > np.abs(u).max() * (1.0 + 1e-13)


def test_minimax_on_line_refuses_a_zero_direction():
    with pytest.raises(ValueError, match="nonzero"):
        minimax_on_line(np.ones(4), np.zeros(4))
    with pytest.raises(ValueError, match="full row rank"):
        MinimaxAllocation(np.ones((2, 4)))
    with pytest.raises(ValueError, match="shape"):
        MinimaxAllocation(np.eye(3))(np.ones(2))


@pytest.mark.parametrize("unavailable", [None, 0, 2])
def test_motor_map_minimax_option_on_the_pyramid_and_unavailable_wheels(unavailable):
    available = np.ones(4, dtype=bool)
    if unavailable is not None:
        available[unavailable] = False
    wheels = WheelArray(DEFAULT_WHEEL_AXES, 3e-4, max_torque=0.01, available=available)
    mn = RWMotorTorque(wheels)
    mm = RWMotorTorque(wheels, allocation="minimax")
    rng = np.random.default_rng(5)
    L_r = rng.normal(size=(400, 3)) * 0.01
    u, u_mn = mm.motor_torque(L_r), mn.motor_torque(L_r)
    np.testing.assert_allclose(mm.body_torque(u), L_r, rtol=0, atol=1e-12 * 0.01)
    assert np.all(np.abs(u).max(axis=1) <= np.abs(u_mn).max(axis=1) * (1.0 + 1e-12))
    if unavailable is None:
        assert np.mean(np.abs(u).max(axis=1) < np.abs(u_mn).max(axis=1) * (1.0 - 1e-6)) > 0.5
    else:  # three wheels on three axes: one solution, the unavailable wheel idle
        np.testing.assert_array_equal(u[:, unavailable], 0.0)
        np.testing.assert_allclose(u, u_mn, rtol=0, atol=1e-15)
    assert mm.motor_torque(L_r[0]).shape == (4,)


def test_motor_map_minimax_on_fewer_control_axes_and_more_wheels():
    rng = np.random.default_rng(8)
    axes = rng.normal(size=(6, 3))
    wheels = WheelArray(axes, 0.05, max_torque=0.1, available=[True, True, False, True, True, True])
    C = np.eye(3)[:2]
    mm = RWMotorTorque(wheels, C, allocation="minimax")
    L_r = rng.normal(size=(50, 3))
    u = mm.motor_torque(L_r)
    np.testing.assert_allclose(mm.body_torque(u) @ C.T, L_r @ C.T, rtol=0, atol=1e-12 * np.abs(L_r).max())
    np.testing.assert_array_equal(u[:, 2], 0.0)
    CG = C @ wheels.axes[wheels.available].T
    for row, b in zip(u, -(L_r @ C.T), strict=True):
        assert np.abs(row).max() == pytest.approx(_linprog_minimax(CG, b), rel=1e-8)


def test_allocation_option_is_checked_and_reaches_the_laws():
    wheels = WheelArray(DEFAULT_WHEEL_AXES, 3e-4, max_torque=0.01)
    with pytest.raises(ValueError, match="allocation"):
        RWMotorTorque(wheels, allocation="l1")
    with pytest.raises(ValueError, match="needs wheels"):
        MRPFeedback(1.0, 1.0, np.eye(3), allocation="minimax")
    pd = MRPFeedback(1.0, 1.0, np.eye(3) * 10.0, wheels=wheels, allocation="minimax")
    assert pd.with_integral_gain(0.01, (18, 1.0)).motor_map.allocation == "minimax"
    steering = MRPSteering(0.1, 0.05, 1.0, np.eye(3) * 10.0, wheels=wheels, allocation="minimax")
    assert steering.motor_map.allocation == "minimax" and "minimax" in repr(steering.motor_map)


def test_momentum_distribution_holds_the_momentum_at_the_least_peak_speed():
    rng = np.random.default_rng(2)
    js, w_max = np.array([3e-4, 3e-4, 4e-4, 3e-4]), np.array([628.0, 628.0, 500.0, 628.0])
    speeds = rng.uniform(-1.0, 1.0, size=(300, 4)) * w_max
    h = (speeds * js) @ DEFAULT_WHEEL_AXES
    best = momentum_distribution(DEFAULT_WHEEL_AXES, js, h, w_max)
    np.testing.assert_allclose((best * js) @ DEFAULT_WHEEL_AXES, h, rtol=0, atol=1e-12 * np.abs(h).max())
    assert np.all(np.abs(best / w_max).max(axis=1) <= np.abs(speeds / w_max).max(axis=1) * (1.0 + 1e-12))
    A = (DEFAULT_WHEEL_AXES * (js * w_max)[:, None]).T
    for row, hb in zip(best[:40], h[:40], strict=True):
        assert np.abs(row / w_max).max() == pytest.approx(_linprog_minimax(A, hb), rel=1e-9)
