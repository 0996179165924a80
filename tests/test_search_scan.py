"""The spiral search scan: its kinematics cover the sphere, the env uses it, and PD with it finds the planet."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from attitude_gym import envs
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.evaluation import rollout
from attitude_gym.guidance.search_scan import SpiralScan

SEARCH = envs.ENV_IDS[2]


def _boresight_path(scan: SpiralScan, duration: float, dt: float = 0.05) -> np.ndarray:
    """Inertial boresight directions when the body turns exactly at the scan rate (exact rotation per small step)."""
    C_NB = np.eye(3)  # body -> inertial
    path = []
    for k in range(int(duration / dt)):
        w1, _ = scan.rate(k * dt + dt / 2)
        path.append(C_NB @ scan.b)
        C_NB = C_NB @ Rotation.from_rotvec(w1 * dt).as_matrix()  # midpoint rate: second order
    return np.array(path)


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = math.pi * (1 + 5**0.5) * i
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


@pytest.mark.parametrize(("speed", "spacing_deg", "boresight"), [(0.05, 32.0, (0, 0, 1)), (0.1, 24.0, (1, 1, 0)), (0.03, 40.0, (0, -1, 0))])
def test_the_spiral_covers_the_sphere_within_half_its_spacing(speed: float, spacing_deg: float, boresight: tuple) -> None:
    scan = SpiralScan(boresight, speed, spacing_deg, sweep_axis_B=(1, 0, 0))
    path = _boresight_path(scan, scan.coverage_time)
    sky = _fibonacci_sphere(3000)
    gap = np.degrees(np.arccos(np.clip(sky @ path.T, -1, 1)).min(axis=1))
    # every direction lies within s/2 of the path (plus the discretisation of the check): a camera with fov > s sees it
    assert gap.max() < spacing_deg / 2 + 1.5, gap.max()
    # and the turns really are spread: a direction at the far side is reached only near the end
    assert gap.max() > spacing_deg / 4
    # the boresight moves at the scan speed over the sky
    step = np.degrees(np.arccos(np.clip(np.sum(path[1:] * path[:-1], axis=1), -1, 1)))
    np.testing.assert_allclose(step, math.degrees(speed * 0.05), rtol=1e-3)


def test_coverage_time_and_rates_follow_the_formulas() -> None:
    scan = SpiralScan((0, 0, 1), 0.05, 32.0)
    s = math.radians(32.0)
    # the spiral ~4 pi cos(beta_0) / (v s), plus the two closing turns (each about a circle at beta_0)
    spiral, end_turns = 4 * math.pi * math.cos(s / 2) / (0.05 * s), 2 * 2 * math.pi * math.sin(s / 2) / 0.05
    assert spiral < scan.coverage_time < spiral + end_turns
    assert scan.max_rate == pytest.approx(0.05 / math.sin(s / 2), rel=1e-3)  # the circle at beta_0: v / sin(beta_0)
    w, _ = scan.rate(0.0)
    assert np.linalg.norm(w) == pytest.approx(scan.max_rate)
    w_mid, _ = scan.rate(scan.coverage_time / 2)  # the great circle: no spin about the boresight
    assert abs(w_mid @ scan.b) < 1e-9 and np.linalg.norm(w_mid) == pytest.approx(0.05)
    h = scan.coverage_time / 512  # one table step: the tables' rates agree with their differences
    for tau in (1.0, 30.0, 100.0, 300.0, 460.0):  # the acceleration is the rate's derivative
        numeric = (scan.rate(tau + h)[0] - scan.rate(tau - h)[0]) / (2 * h)
        np.testing.assert_allclose(scan.rate(tau)[1], numeric, rtol=0.02, atol=1e-7)
    np.testing.assert_allclose(scan.rate(scan.coverage_time + 5.0)[0], scan.rate(5.0)[0], atol=1e-12)  # it repeats


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"speed": 0.0}, "scan speed"),
        ({"spacing_deg": 180.0}, r"spacing_deg must be in \[0.1, 180\)"),
        ({"spacing_deg": 1e-150}, r"spacing_deg must be in \[0.1, 180\)"),  # divided by zero (found by the reliability fuzz)
        ({"spacing_deg": float("nan")}, "spacing_deg"),
        ({"boresight_B": (0, 0, 0)}, "non-zero"),
    ],
)
def test_bad_scan_settings_are_named(kwargs: dict, match: str) -> None:
    args = {"boresight_B": (0, 0, 1), "speed": 0.05, "spacing_deg": 32.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        SpiralScan(**args)
    with pytest.raises(ValueError, match="tau must be a finite time"):
        SpiralScan((0, 0, 1), 0.05, 32.0).rate(-1.0)


def test_the_env_search_mode_follows_the_scan_and_restarts_it_when_the_heading_is_lost() -> None:
    env = gym.make(SEARCH, heading_noise_deg=0.0)
    scan = env.unwrapped.core.scan
    assert env.observation_space.shape == (20,)
    restarted = 0
    for seed in range(40):  # uncontrolled: the planet drifts in and out of view on some seeds
        obs, info = env.reset(seed=seed)
        last_heading, found = 0.0, False
        for _ in range(300):
            obs, _, _, _, info = env.step(np.zeros(3, np.float32))
            t = info["time"]
            if info["reference_valid"]:
                last_heading, found = t, True
                assert obs[19] == 0.0
                continue
            restarted += found
            w, dw = scan.rate(t - last_heading)
            np.testing.assert_allclose(info["omega_RN_B"], w, atol=1e-12)
            np.testing.assert_allclose(info["domega_RN_B"], dw, atol=1e-12)
            assert obs[19] == pytest.approx(((t - last_heading) % scan.coverage_time) / scan.coverage_time, abs=1e-6)
        if restarted:
            break
    assert restarted  # a search that began after a heading was lost, with its own clock
    env.close()
    with pytest.raises(ValueError, match="search_pattern must be one of"):
        gym.make(SEARCH, search_pattern="zigzag")
    with pytest.raises(ValueError, match=r"scan_speed=10 rad/s .* gives the spiral scan a largest rate of 36.28 rad/s"):
        gym.make(SEARCH, scan_speed=10.0)


def test_pd_with_the_spiral_finds_the_planet_where_the_memo_search_mostly_does_not() -> None:
    seeds = range(3000, 3040)
    found = {}
    for pattern in ("body_fixed", "spiral"):
        kw = {"search_pattern": pattern}
        env = gym.make(SEARCH, **kw)
        pd = MRPFeedback.from_env(env)
        env.close()
        ro = rollout(pd, SEARCH, seeds, kw)
        found[pattern] = float((ro.attitude_error_deg[-30:] < 1.0).all(axis=0).mean())
    assert found["spiral"] >= 0.95 and found["body_fixed"] <= 0.6, found
