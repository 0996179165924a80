"""Wheel-failure levels by mechanism (issue 27 part 3): the failure window's pair, the failure set at reset, the loaded
level's schedule, and the momentum-feasibility bound (``agents.wheel_failure``), as formulas and against flown episodes."""

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.agents import wheel_failure
from attitude_gym.agents.control.families import FDI_FAMILIES, PD, STEERING
from attitude_gym.agents.evaluation import FAILURE_METRICS, evaluate, failure_metrics, rollout, success_given_feasible
from attitude_gym.envs import uncertainty_levels
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES, DEFAULT_WHEEL_INERTIA, DEFAULT_WHEEL_MAX_SPEED, DEFAULT_WHEEL_MAX_TORQUE
from attitude_gym.guidance.kinematics import mrp_to_dcm

SPIN_WHEELS, POINT_WHEELS = envs.WHEEL_ENV_IDS
FAILURE = uncertainty_levels.FAMILY_BY_NAME["wheel failure"]


def _vec(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


# ------------------------------------------------------------------------------- the env options
def test_a_window_pair_draws_the_failure_time_in_it_and_a_scalar_window_is_unchanged():
    n = 4000
    vec = _vec(SPIN_WHEELS, n, wheel_failure_probability=1.0, wheel_failure_window=(150.0, 300.0))
    vec.reset(seed=5)
    t = vec.unwrapped.core.episode_uncertainty["failure_time"]
    assert np.all((t >= 150.0) & (t < 300.0))
    assert abs(t.mean() - 225.0) < 4 * 150.0 / np.sqrt(12 * n)
    # the pair (0, w) and the scalar w draw the same times, bit for bit (the scalar path is the one before the pair)
    a, b = (
        _vec(SPIN_WHEELS, 64, wheel_failure_probability=1.0, wheel_failure_window=40.0),
        _vec(SPIN_WHEELS, 64, wheel_failure_probability=1.0, wheel_failure_window=(0.0, 40.0)),
    )
    a.reset(seed=3), b.reset(seed=3)
    ua, ub = a.unwrapped.core.episode_uncertainty, b.unwrapped.core.episode_uncertainty
    assert np.array_equal(ua["failure_time"], ub["failure_time"]) and np.array_equal(ua["failed_wheel"], ub["failed_wheel"])


@pytest.mark.parametrize(
    ("window", "match"),
    [
        ((10.0, 5.0), r"needs start < end"),
        ((-1.0, 5.0), r"wheel_failure_window's start must be in \[0, 1e\+07\] s"),
        ((0.0, 2e7), r"wheel_failure_window's end must be in \(0, 1e\+07\] s"),
        ((1.0, 2.0, 3.0), r"a window \[s\] or a pair"),
    ],
)
def test_a_bad_window_pair_is_refused_naming_it(window, match):
    with pytest.raises(ValueError, match=match):
        gym.make(SPIN_WHEELS, wheel_failure_probability=1.0, wheel_failure_window=window)


def test_the_failure_set_at_reset_replaces_the_draw_and_happens_then():
    vec = _vec(SPIN_WHEELS, 3, wheel_failure_probability=1.0)
    core = vec.unwrapped.core
    vec.reset(seed=[1, 2, 3], options={"failed_wheel": [2, -1, 0], "failure_time": [4.0, 0.0, 7.5]})
    u = core.episode_uncertainty
    assert u["failed_wheel"].tolist() == [2, -1, 0] and u["failure_time"].tolist() == [4.0, 0.0, 7.5]
    for k in range(10):
        start = float(core.time[0])
        info = vec.step(np.full((3, 4), 0.5, dtype=np.float32))[4]
        assert (info["wheel_torques"][0, 2] == 0.0) == (start >= 4.0), k
        assert (info["wheel_torques"][2, 0] == 0.0) == (start >= 7.5), k
        assert np.all(info["wheel_torques"][1] != 0.0)
    # without the options the next reset draws again
    vec.reset(seed=[1, 2, 3])
    drawn = core.episode_uncertainty["failed_wheel"]
    assert np.all(drawn >= 0)


@pytest.mark.parametrize(
    ("kwargs", "options", "match"),
    [
        ({}, {"failed_wheel": 1, "failure_time": 3.0}, "need wheel failures on: give wheel_failure_probability > 0"),
        ({"wheel_failure_probability": 1.0}, {"failed_wheel": 1}, "go together"),
        ({"wheel_failure_probability": 1.0}, {"failed_wheel": 4, "failure_time": 3.0}, r"wheel indices in \[-1, 3\]"),
        ({"wheel_failure_probability": 1.0}, {"failed_wheel": 1.5, "failure_time": 3.0}, r"wheel indices in \[-1, 3\]"),
        ({"wheel_failure_probability": 1.0}, {"failed_wheel": 1, "failure_time": -1.0}, r"finite times >= 0"),
        ({"wheel_failure_probability": 1.0}, {"failed_wheel": [1, 2], "failure_time": 3.0}, r"has shape \(2,\); give a scalar or \(1,\)"),
    ],
)
def test_bad_failure_reset_options_are_refused_naming_them(kwargs, options, match):
    env = gym.make(SPIN_WHEELS, **kwargs)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=1, options=options)


def test_the_failure_levels_are_env_options_of_their_mechanism():
    assert list(FAILURE.levels) == ["moderate", "early", "loaded", "settled"] and FAILURE.scheduled == ("loaded",)
    for level, kwargs in FAILURE.levels.items():
        vec = _vec(SPIN_WHEELS, 500, **kwargs)
        vec.reset(seed=11)
        t = vec.unwrapped.core.episode_uncertainty["failure_time"]
        low, high = {"moderate": (0, 150), "early": (0, 1), "loaded": (0, 150), "settled": (150, 300)}[level]
        assert np.all((t >= low) & (t < high)), level


# ------------------------------------------------------------------------------- the bound, as a formula
JS, W_MAX, U_MAX = DEFAULT_WHEEL_INERTIA, DEFAULT_WHEEL_MAX_SPEED, DEFAULT_WHEEL_MAX_TORQUE
INERTIA = np.diag([10.0, 9.0, 7.0])
EPSILON = U_MAX * 0.1 / (JS * W_MAX)  # the speed limiter's one-step overshoot with dt = 0.1 s: 0.005


class _State:
    """A hand-made end state of the default pyramid, one spacecraft with R = N = B and the reference at rest."""

    def __init__(self, wheel_speeds, failed, omega=(0.0, 0.0, 0.0), free_axis_B=None):
        self.wheel_inertia, self.wheel_max_speed, self.wheel_max_torque, self.dt = np.full(4, JS), np.full(4, W_MAX), np.full(4, U_MAX), 0.1
        self.sigma_BN, self.sigma_BR, self.omega_RN_B = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3))
        self.omega_BN_B = np.array([omega], dtype=np.float64)
        self.wheel_speeds = np.array([wheel_speeds], dtype=np.float64)
        self.wheel_axes = DEFAULT_WHEEL_AXES[None].copy()
        self.inertia = INERTIA[None]
        self.failed_wheel, self.failure_time = np.array([failed]), np.array([10.0])
        self.free_axis_B, self.control_period = free_axis_B, 1.0
        # the path of a 300 s episode whose last 30 s sit at this end state (the reference at rest: R = N = B)
        self.path_time = np.arange(1.0, 301.0)
        self.path_sigma_BN, self.path_sigma_BR, self.path_omega_RN_B = (np.zeros((300, 1, 3)) for _ in range(3))


def _with_body_momentum(h_B, dead_speed=0.0, f=2):
    """An end state whose healthy wheels rest and whose body rate holds what they must take: ``[M_f] omega = h_B``."""
    g = DEFAULT_WHEEL_AXES
    omega = np.linalg.solve(INERTIA - JS * np.outer(g[f], g[f]), h_B)
    speeds = np.zeros(4)
    speeds[f] = dead_speed - g[f] @ omega  # the dead wheel's absolute speed: dead_speed
    return _State(speeds, failed=f, omega=omega)


def test_the_bound_is_the_healthy_wheels_unique_speeds_at_the_reference():
    """Three healthy wheels at a fraction s of their limit hold what they hold: x* = s, feasible or not."""
    for s in (0.3, 0.999, 1.001, 1.6):
        (x,) = wheel_failure.required_speed_fraction(_State([s * W_MAX, -s * W_MAX, 0.0, s * W_MAX], failed=2))  # wheel 2 dead, at rest
        assert x == pytest.approx(s, rel=1e-12)
    # momentum in the body's rate must move into the healthy wheels at the reference (the reference at rest)
    g = DEFAULT_WHEEL_AXES
    (x,) = wheel_failure.required_speed_fraction(_with_body_momentum(JS * W_MAX * 0.8 * (g[0] - g[1] + g[3])))
    assert x == pytest.approx(0.8, rel=1e-9)
    # the dead wheel keeps its absolute momentum: a dead wheel at its limit that holds all the momentum asks nothing
    assert wheel_failure.required_speed_fraction(_State([0.0, 0.0, W_MAX, 0.0], failed=2))[0] == pytest.approx(0.0, abs=1e-12)
    # the same wheel at its limit with the opposite momentum in the body: the others must cancel it, 1.5 times a wheel
    stuck = _with_body_momentum(-1.5 * JS * W_MAX * g[2], dead_speed=W_MAX)
    assert wheel_failure.required_speed_fraction(stuck)[0] == pytest.approx(1.5, rel=1e-9)


def test_the_bound_credits_the_success_tolerance_and_the_limiter_only():
    """Zero tolerance: feasible iff x* <= 1 + the limiter's overshoot; a 1 deg tolerance lowers x* by its credit only."""
    for s in (0.999, 1.0 + EPSILON / 2, 1.0 + 2 * EPSILON, 1.1):
        state = _State([s * W_MAX, -s * W_MAX, 0.0, s * W_MAX], failed=2)
        assert wheel_failure.tolerance_credit(state, 0.0, 30.0)[0] == 0.0
        assert bool(wheel_failure.momentum_feasible(state, 0.0, 30.0)[0]) == (s <= 1.0 + EPSILON)
        credit = wheel_failure.tolerance_credit(state, 1.0, 30.0)[0]
        assert 0.0 < credit < 0.2
        assert bool(wheel_failure.momentum_feasible(state, 1.0, 30.0)[0]) == (s - credit <= 1.0 + EPSILON)
    g = DEFAULT_WHEEL_AXES
    clearly_not = _with_body_momentum(-1.5 * JS * W_MAX * g[2], dead_speed=W_MAX)
    clearly = _with_body_momentum(JS * W_MAX * 0.3 * (g[0] - g[1] + g[3]))
    assert not wheel_failure.momentum_feasible(clearly_not, 1.0, 30.0)[0] and wheel_failure.momentum_feasible(clearly, 1.0, 30.0)[0]


def test_the_held_bound_follows_the_flown_reference_and_a_failure_inside_the_hold():
    """The hold's mean momentum is the reference's over the steps the wheel was dead; a failure late in the hold has a
    larger credit (the mean rate error over L seconds is at most 2 theta / L)."""
    g = DEFAULT_WHEEL_AXES
    state = _with_body_momentum(JS * W_MAX * 0.8 * (g[0] - g[1] - g[3]))  # three wheels: 0.8 each; four: 0.4 (null space)
    assert wheel_failure.held_speed_fraction(state, 30.0)[0] == pytest.approx(0.8, rel=1e-9)
    early = wheel_failure.tolerance_credit(state, 1.0, 30.0)[0]
    state.failure_time = np.array([295.0])  # dead for the last 5 steps of the hold only
    late = wheel_failure.tolerance_credit(state, 1.0, 30.0)[0]
    assert late > early
    state.failure_time = np.array([400.0])  # never took effect: every wheel healthy, the four share the momentum
    assert wheel_failure.held_speed_fraction(state, 30.0)[0] == pytest.approx(0.4, rel=1e-9)


def test_a_free_axis_can_only_make_the_bound_lower():
    speeds = [300.0, -500.0, 0.0, 450.0]
    fixed = wheel_failure.required_speed_fraction(_State(speeds, failed=2))[0]
    free = wheel_failure.required_speed_fraction(_State(speeds, failed=2, free_axis_B=np.array([0.0, 0.0, 1.0])))[0]
    assert free <= fixed * (1 + 1e-12)
    # about the axis of the stored momentum itself a rotation changes nothing
    h = JS * (np.array(speeds) @ DEFAULT_WHEEL_AXES)
    along = wheel_failure.required_speed_fraction(_State(speeds, failed=2, free_axis_B=h / np.linalg.norm(h)))[0]
    assert along == pytest.approx(fixed, rel=1e-9)


def _momentum_N(state):
    """The total angular momentum in N [N m s], (N, 3), of a final state (``H = [I] omega + sum Js Omega g``)."""
    H_B = np.einsum("nij,nj->ni", state.inertia, state.omega_BN_B) + np.einsum(
        "nw,nwi->ni", state.wheel_inertia * state.wheel_speeds, state.wheel_axes
    )
    return np.einsum("nji,nj->ni", mrp_to_dcm(state.sigma_BN), H_B)


def test_the_rollout_bound_is_the_formula_on_the_state_its_episode_ends_in():
    """The rollout's x* is the formula on the core's state after the last step (not the next episode's reset state), and
    the momentum the bound takes as conserved is: the same in N at the start and at the end of an episode with a failure."""
    kw = {"wheel_failure_probability": 1.0, "wheel_failure_window": 20.0, "max_episode_steps": 40}
    seeds = [4, 5]
    vec = _vec(SPIN_WHEELS, 2, **kw)
    core, law = vec.unwrapped.core, PD.controller(vec, PD.rule)
    obs, _ = vec.reset(seed=seeds)
    start = wheel_failure.FinalState(core)
    start.record(core, {"sigma_BR": core.guid.sigma_BR, "omega_RN_B": core.guid.omega_RN_B}, np.ones(2, dtype=bool))
    for _ in range(40):
        obs, _, _, _, info = vec.step(law.predict(obs)[0])
    end = wheel_failure.FinalState(core)
    end.record(core, info, np.ones(2, dtype=bool))
    assert np.all(end.failed_wheel >= 0) and np.all(end.failure_time < 20.0)
    np.testing.assert_allclose(_momentum_N(end), _momentum_N(start), rtol=1e-9, atol=1e-12)
    ro = rollout(law, SPIN_WHEELS, seeds, kw)
    assert ro.final_state is not None
    for name in ("sigma_BN", "omega_BN_B", "wheel_speeds", "sigma_BR", "omega_RN_B", "failed_wheel", "failure_time"):
        assert np.array_equal(getattr(ro.final_state, name), getattr(end, name)), name
    m = failure_metrics(ro)
    assert np.array_equal(m["required_speed_fraction"], wheel_failure.required_speed_fraction(end))
    assert rollout(law, SPIN_WHEELS, seeds, {"max_episode_steps": 40}).final_state is None  # failures off: no bound


# ------------------------------------------------------------------------------- against flown episodes
@pytest.mark.slow
@pytest.mark.parametrize("env_id", envs.WHEEL_ENV_IDS)
def test_no_controller_succeeds_where_the_bound_says_infeasible(env_id):
    """PD, steering and PD+FDI on 24 seeds of every failure level: every success is on a feasible seed; the loaded
    level strands in the reference PD's dead wheel exactly its nominal peak."""
    seeds = list(range(70_000_000, 70_000_024))
    env = gym.make(env_id)
    laws = {"pd": wheel_failure.reference_law(env), "steering": STEERING.controller(env, STEERING.rule)}
    laws["pd_fdi"] = FDI_FAMILIES["pd_fdi"].controller(env, PD.rule)
    env.close()
    nominal = rollout(laws["pd"], env_id, seeds, {})
    peak = (np.abs(nominal.wheel_speeds) / nominal.wheel_max_speed).max(axis=(0, 2))
    loaded = wheel_failure.loaded_failures(nominal)
    checked = 0
    for level, kwargs in FAILURE.levels.items():
        options = loaded if level in FAILURE.scheduled else None
        for name, law in laws.items():
            _, m = evaluate(law, env_id, seeds, kwargs, reset_options=options)
            assert set(FAILURE_METRICS) <= set(m)
            infeasible_successes = (m["success"] > 0) & (m["momentum_feasible"] == 0)
            assert not infeasible_successes.any(), (level, name, m["required_speed_fraction"][infeasible_successes])
            checked += int((m["momentum_feasible"] == 0).sum())
            if level == "loaded" and name == "pd":
                np.testing.assert_allclose(m["stranded_speed_fraction"], peak, rtol=1e-12)
            if level == "early":
                assert np.all(m["stranded_speed_fraction"] <= 0.2)
            sf = success_given_feasible(m)
            assert np.isnan(sf) or 0.0 <= sf <= 1.0
    assert checked > 0  # the property was tested on infeasible seeds, not only feasible ones


def test_the_guide_table_is_the_committed_measurement():
    """docs/guide/uncertainty.md's failure-level table is experiments/failure_levels/results.json, cell by cell."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    cells = json.loads((root / "experiments" / "failure_levels" / "results.json").read_text())["cells"]
    text = (root / "docs" / "guide" / "uncertainty.md").read_text()
    for env_id, levels in cells.items():
        for level, laws in levels.items():
            figures = [f"{100 * c['success']:.0f} ({100 * c['bound']:.0f}; {100 * c['success_given_feasible']:.0f})" for c in laws.values()]
            line = f"| {env_id.split('/')[-1]} | {level} | " + " | ".join(figures) + f" | {laws['PD']['stranded']:.2f} |"
            assert line in text, line
            assert all(c["infeasible_successes"] == 0 for c in laws.values()), (env_id, level)


@pytest.mark.slow
def test_the_failure_levels_script_runs_and_writes_its_table(tmp_path):
    import importlib.util
    import json
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "experiments" / "failure_levels.py"
    spec = importlib.util.spec_from_file_location("failure_levels", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["failure_levels"] = module
    spec.loader.exec_module(module)
    module.main(["--seeds", "2", "--out", str(tmp_path)])
    cells = json.loads((tmp_path / "results.json").read_text())["cells"]
    assert list(cells) == list(envs.WHEEL_ENV_IDS) and all(list(levels) == list(FAILURE.levels) for levels in cells.values())
    assert all(c["infeasible_successes"] == 0 for levels in cells.values() for laws in levels.values() for c in laws.values())
    assert (tmp_path / "table.md").read_text().count("| OpNavPointWheels-v0 |") == len(FAILURE.levels)
