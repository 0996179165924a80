"""The observation scaling: bounds, exact inverse, magnification of small errors, linear mode."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.guidance.messages import AttGuidMsg

vec = arrays(np.float64, (4, 3), elements=st.floats(-3.0, 3.0, allow_nan=False))


def _msg(v, scaling):
    return AttGuidMsg(v[0] * 0.3, v[1] * scaling.rate_scale, v[2] * scaling.rate_scale, v[3] * scaling.accel_scale)


@pytest.mark.parametrize("mode", ["sqrt", "linear", "hybrid"])
@given(v=vec)
def test_encode_is_bounded_and_decode_inverts_below_saturation(mode, v):
    sc = ObservationScaling(mode=mode)
    g = _msg(v, sc)
    obs = sc.encode(g)
    assert obs.shape == (sc.size,)
    assert np.all(np.abs(obs) <= 1.0)
    back = sc.decode(obs)
    for k, (name, scale) in enumerate(
        zip(("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"), (1.0, sc.rate_scale, sc.rate_scale, sc.accel_scale), strict=True)
    ):
        x = getattr(g, name) / scale
        saturated = np.linalg.norm(x) > 1.0 if mode == "sqrt" else np.any(np.abs(x) > 1.0)
        if not saturated:
            np.testing.assert_allclose(getattr(back, name), getattr(g, name), atol=1e-15 * scale, rtol=1e-12)
        elif mode == "sqrt":  # saturated: direction kept, norm clipped to the scale
            np.testing.assert_allclose(np.linalg.norm(obs[3 * k : 3 * k + 3]), 1.0)


def test_sqrt_mode_magnifies_small_errors():
    sc = ObservationScaling(mode="sqrt")
    sigma = np.tan(np.radians(0.01) / 4) * np.array([1.0, 0.0, 0.0])  # 0.01 deg
    g = AttGuidMsg(sigma, np.zeros(3), np.zeros(3), np.zeros(3))
    assert sc.encode(g)[0] == pytest.approx(np.sqrt(sigma[0]))
    assert sc.encode(g)[0] > 100 * sigma[0]


def test_hybrid_appends_the_magnified_errors_to_the_linear_entries():
    rng = np.random.default_rng(3)
    g = AttGuidMsg(*(rng.normal(size=3) * 0.01 for _ in range(4)))
    hybrid, linear, sqrt = (ObservationScaling(mode=m).encode(g) for m in ("hybrid", "linear", "sqrt"))
    np.testing.assert_array_equal(hybrid[:12], linear)
    np.testing.assert_array_equal(hybrid[12:], sqrt[:6])


def test_batch_and_bad_input():
    sc = ObservationScaling()
    rng = np.random.default_rng(0)
    g = AttGuidMsg(*(rng.normal(size=(7, 3)) * 0.1 for _ in range(4)))
    batch = sc.encode(g)
    for i in range(7):
        np.testing.assert_array_equal(batch[i], sc.encode(g[i]))
    with pytest.raises(ValueError, match="observation_scaling"):
        ObservationScaling(mode="log")
    with pytest.raises(ValueError, match="rate_scale"):
        ObservationScaling(rate_scale=0.0)
    with pytest.raises(ValueError, match="at least 12"):
        sc.decode(np.zeros(5))
