"""Rendering: rgb_array frames from the envs and the vector env, determinism, RecordVideo, errors."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("matplotlib")

from attitude_gym import envs  # noqa: F401  (registers the ids)
from attitude_gym.envs.rendering import Renderer, view_matrix

ROOT = Path(__file__).resolve().parents[1]
POINT_IDS = ["AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0"]
ALL_IDS = [*POINT_IDS, "AttitudeGym/OpNavSearch-v0"]


def _actions(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, (n, 3)).astype(np.float32)


def _state(**overrides):
    """A hand-made render state (what ``AttitudeCore.render_state`` returns)."""
    c, s = np.cos(0.4), np.sin(0.4)
    BN = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    state = {
        "BN": BN,
        "RN": np.eye(3),
        "axis_N": BN[2].copy(),
        "target_N": np.array([0.6, 0.0, 0.8]),
        "attitude_error_deg": 36.9,
        "rate_error": 0.01,
        "torque_B": np.array([0.02, -0.05, 0.0]),
        "max_torque": np.array([0.05, 0.05, 0.05]),
        "time": 12.0,
        "reference_valid": True,
    }
    state.update(overrides)
    return state


def _check_frame(frame, shape=None):
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3
    if shape is not None:
        assert frame.shape == shape
    assert frame.min() < 100 and frame.max() == 255  # something is drawn on the white background


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_rgb_array_frames(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=3)
    first = env.render()
    _check_frame(first)
    assert first.shape == (480, 480, 3)
    frames = [first]
    for a in _actions(5):
        env.step(a)
        frames.append(env.render())
    for f in frames:
        _check_frame(f, first.shape)
    # the attitude (and time) changed, so the picture did
    assert not np.array_equal(frames[0], frames[-1])
    env.close()


@pytest.mark.parametrize("env_id", POINT_IDS)
def test_frame_changes_with_attitude_only(env_id):
    """Same time and torque, a different attitude: the 3D view differs."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=1, options={"sigma_BN": np.array([0.1, 0.0, 0.0]), "omega_BN_B": np.zeros(3)})
    f1 = env.render()
    env.reset(seed=1, options={"sigma_BN": np.array([0.0, 0.3, 0.1]), "omega_BN_B": np.zeros(3)})
    f2 = env.render()
    assert f1.shape == f2.shape
    assert not np.array_equal(f1, f2)
    env.close()


@pytest.mark.parametrize("env_id", POINT_IDS)
def test_identical_states_give_identical_frames(env_id):
    e1 = gym.make(env_id, render_mode="rgb_array")
    e2 = gym.make(env_id, render_mode="rgb_array")
    e1.reset(seed=7)
    e2.reset(seed=7)
    for a in _actions(4, seed=2):
        e1.step(a)
        e2.step(a)
    f1, f2 = e1.render(), e2.render()
    assert np.array_equal(f1, f2)
    # rendering again, after a different frame, gives the same pixels (no leftovers)
    state = e1.unwrapped.core.render_state(0)
    r = e1.unwrapped._renderer
    r.draw(_state())
    assert np.array_equal(r.draw(state), f1)
    e1.close()
    e2.close()


def test_renderer_deterministic_and_independent():
    r1, r2 = Renderer("rgb_array", title="T"), Renderer("rgb_array", title="T")
    a = r1.draw(_state())
    b = r1.draw(_state(time=99.0, torque_B=np.array([-0.05, 0.05, 0.01])))
    assert not np.array_equal(a, b)
    assert np.array_equal(r1.draw(_state()), a)
    assert np.array_equal(r2.draw(_state()), a)
    # the returned frame is a copy, not a view of the canvas buffer
    a_copy = a.copy()
    r1.draw(_state(time=5.0))
    assert np.array_equal(a, a_copy)
    r1.close()
    r2.close()


def test_frames_ignore_user_rcparams():
    import matplotlib

    ref = Renderer("rgb_array").draw(_state())
    with matplotlib.rc_context(
        {"lines.linewidth": 9.0, "font.size": 30, "font.family": "serif", "patch.linewidth": 5.0, "text.hinting": "no_hinting"}
    ):
        r = Renderer("rgb_array")
        frame = r.draw(_state())
    assert np.array_equal(frame, ref)
    with matplotlib.rc_context({"text.hinting": "no_hinting", "path.simplify": False}):
        assert np.array_equal(r.draw(_state()), ref)


@pytest.mark.parametrize("size", [(320, 240), (333, 211), (640, 480), (480, 600)])
def test_size(size):
    r = Renderer("rgb_array", size=size)
    frame = r.draw(_state())
    _check_frame(frame, (size[1], size[0], 3))
    r.close()


def test_invalid_reference_and_degenerate_vectors():
    r = Renderer("rgb_array")
    valid = r.draw(_state())
    invalid = r.draw(_state(reference_valid=False, attitude_error_deg=0.0))
    assert not np.array_equal(valid, invalid)
    # degenerate input does not break the frame
    for bad in (
        _state(target_N=np.zeros(3)),
        _state(target_N=np.full(3, np.nan)),
        _state(axis_N=np.array([0.6, 0.0, 0.8])),  # on the target: no arc
        _state(axis_N=-np.array([0.6, 0.0, 0.8])),  # opposite to the target
        _state(max_torque=np.zeros(3)),
        _state(torque_B=np.array([1.0, -1.0, np.nan])),
        _state(BN=np.eye(3), RN=np.eye(3), axis_N=np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)),
    ):
        _check_frame(r.draw(bad), valid.shape)
    # a vector along the line of sight
    towards = view_matrix()[2]
    _check_frame(r.draw(_state(target_N=towards, axis_N=-towards)), valid.shape)
    r.close()


def test_view_matrix_is_a_rotation():
    V = view_matrix()
    assert np.allclose(V @ V.T, np.eye(3))
    assert np.isclose(np.linalg.det(V), 1.0)
    assert V[1, 2] > 0  # n3 points up on the screen


@pytest.mark.parametrize("env_id", POINT_IDS)
def test_vector_env_render(env_id):
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    for f in frames:
        _check_frame(f, (480, 480, 3))
    assert not np.array_equal(frames[0], frames[1])  # different seeds, different attitudes
    venv.step(_actions(3))
    frames2 = venv.render()
    assert len(frames2) == 3 and all(f.shape == frames[0].shape for f in frames2)
    # after reset, sub-env i is in the state of the single env reset with seed i, and draws the same
    renderer = venv.unwrapped._renderer
    for i in range(2):
        env = gym.make(env_id)
        env.reset(seed=i)
        assert np.array_equal(renderer.draw(env.unwrapped.core.render_state(0)), frames[i])
        env.close()
    venv.close()


@pytest.mark.parametrize("env_id", POINT_IDS)
def test_render_without_mode_warns(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    env.close()
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert venv.render() is None
    venv.close()


@pytest.mark.parametrize("env_id", POINT_IDS)
def test_unknown_render_mode_raises(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gym.make warns about the mode before the env raises
        with pytest.raises(ValueError, match="render_mode"):
            gym.make(env_id, render_mode="rgb")
        with pytest.raises(ValueError, match="render_mode"):
            gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", render_mode="ansi")
    with pytest.raises(ValueError, match="render_mode"):
        Renderer("rgb")


@pytest.mark.parametrize("size", [(10, 10), (480,), (480.5, 480), "big"])
def test_bad_size_raises(size):
    with pytest.raises(ValueError, match="size"):
        Renderer("rgb_array", size=size)


def test_close():
    r = Renderer("rgb_array")
    r.draw(_state())
    r.close()
    r.close()  # idempotent
    with pytest.raises(RuntimeError, match="close"):
        r.draw(_state())
    env = gym.make(POINT_IDS[0], render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    env.close()
    env.reset(seed=0)
    _check_frame(env.render())  # a new renderer after close
    env.close()


def test_missing_matplotlib_raises_importerror(monkeypatch):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r"pip install \"attitude-gym\[render\]\""):
        Renderer("rgb_array")


def test_human_without_display_warns_once_and_draws_off_screen():
    """With a non-interactive backend (as on a headless machine) human mode warns once, draws, and returns None."""
    code = (
        "import warnings\n"
        "import gymnasium as gym; from attitude_gym import envs\n"
        "from attitude_gym.envs.rendering import Renderer\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        "    r = Renderer('human')\n"
        "    env = gym.make('AttitudeGym/OrbitAxisSpin-v0', render_mode='human')\n"
        "    env.reset(seed=0)\n"
        "    env.step(env.action_space.sample())\n"
        "    assert env.render() is None\n"
        "    env.close()\n"
        "ours = [str(w.message) for w in caught if 'cannot show a window' in str(w.message)]\n"
        "assert len(ours) == 1 and 'rgb_array' in ours[0], [str(w.message) for w in caught]\n"
        "print('ok')\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env = {**env, "MPLBACKEND": "agg", "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "ok" in out.stdout


_RENDER_UNDER_ERRORS = """
import warnings
import matplotlib
warnings.simplefilter("error", DeprecationWarning)
warnings.simplefilter("error", matplotlib.MatplotlibDeprecationWarning)
import gymnasium as gym; from attitude_gym import envs
from attitude_gym.envs.rendering import Renderer
for env_id in envs.ENV_IDS[:2]:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        assert env.render().shape == (480, 480, 3)
        env.step(env.action_space.sample())
    env.close()
print("ok", matplotlib.__version__)
"""


def test_rendering_emits_no_deprecation_warning():
    """Each frame of the installed matplotlib under warnings-as-errors (fresh interpreter: nothing imported before)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _RENDER_UNDER_ERRORS], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-3000:]


@pytest.mark.slow
def test_rendering_emits_no_deprecation_warning_on_the_newest_matplotlib(tmp_path):
    """The same on the newest matplotlib release (3.11 deprecated style.core and the kerning/hinting rcParams).

    The project's own environment may hold an older one (the Basilisk wheel caps it), so the newest is
    installed beside it, without dependencies, into a temporary directory; skipped when PyPI is unreachable.
    """
    import matplotlib

    target = tmp_path / "newest"
    pip = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), "matplotlib>=3.11"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if pip.returncode != 0:
        pytest.skip(f"cannot install the newest matplotlib (offline?): {pip.stderr[-300:]}")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(target), str(ROOT), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-c", _RENDER_UNDER_ERRORS], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    version = out.stdout.split()[-1]
    assert tuple(int(x) for x in version.split(".")[:2]) >= (3, 11), (version, matplotlib.__version__)


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    folder = tmp_path / "videos"
    env = RecordVideo(gym.make(POINT_IDS[0], render_mode="rgb_array"), str(folder), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    for a in _actions(12):
        env.step(a)
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos and all(v.stat().st_size > 0 for v in videos)
