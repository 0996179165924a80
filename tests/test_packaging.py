"""Packaging (issue 20): an env-only base install, the [train] extra, RLlib in its own venv, the licence, a clean wheel build."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PROJECT = PYPROJECT["project"]


def _name(requirement: str) -> str:
    return re.split(r"[\s<>=!~;\[]", requirement, maxsplit=1)[0].lower()


def _extra(name: str) -> set[str]:
    """The requirement names of an extra, its self-references (attitude-gym[...]) expanded."""
    out: set[str] = set()
    for req in PROJECT["optional-dependencies"][name]:
        inner = re.fullmatch(r"attitude-gym\[([\w,\s-]+)\]", req.strip())
        out |= set().union(*(_extra(x.strip()) for x in inner.group(1).split(","))) if inner else {_name(req)}
    return out


# everything `from attitude_gym import envs` / `from attitude_gym import guidance` must not need (the training stack, rendering, RLlib)
NOT_IN_THE_BASE = ("torch", "stable_baselines3", "tensorboard", "matplotlib", "yaml", "tqdm", "rich", "ray", "scipy", "torchrl")


def test_the_base_install_is_what_import_envs_needs_and_train_has_the_rest():
    assert {_name(r) for r in PROJECT["dependencies"]} == {"numpy", "numba", "gymnasium"}
    assert {"stable-baselines3", "torch", "tensorboard", "tqdm", "rich", "pyyaml", "matplotlib"} <= _extra("train")
    assert "torch>=2.3,<=2.13.0" in PROJECT["optional-dependencies"]["train"]  # the pinned CPU build stays in range
    assert _extra("render") == {"matplotlib"}


def test_envs_and_guidance_work_without_the_training_stack():
    """An env-only install, emulated: the training stack and matplotlib cannot be imported; envs still make, step and
    vectorise, and render() says how to install what it needs."""
    code = f"""
import sys
for name in {NOT_IN_THE_BASE!r}:
    sys.modules[name] = None  # import name -> ImportError, as if not installed
import gymnasium as gym, numpy as np
from attitude_gym import envs, guidance
for env_id in envs.ENV_IDS:
    env = gym.make(env_id)
    env.reset(seed=0)
    assert np.all(np.isfinite(env.step(np.zeros(3, dtype=np.float32))[0]))
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    vec.step(np.zeros((2, 3), dtype=np.float32))
env = gym.make(envs.ENV_IDS[0], render_mode="rgb_array")
env.reset(seed=0)
try:
    env.render()
except ImportError as exc:
    assert 'pip install "attitude-gym[render]"' in str(exc), exc
else:
    raise AssertionError("render() without matplotlib did not raise")
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]


def test_rllib_and_its_gymnasium_pin_stay_out_of_the_main_venv():
    """ray[rllib]==2.61.0 pins gymnasium 1.2.2: the main venv (dev, bsk) has no ray, the RLlib venv has it."""
    assert "ray" not in _extra("dev") | _extra("bsk") | _extra("train")
    assert "ray[rllib]==2.61.0" in PROJECT["optional-dependencies"]["rllib"]
    assert {"stable-baselines3", "torch"} <= _extra("rllib") and {"pytest", "hypothesis"} <= _extra("test")


def test_make_test_runs_the_whole_suite_across_the_two_venvs():
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    out = subprocess.run(["make", "-n", "-B", "test"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    main = [line for line in lines if line.startswith(".venv/bin/python -m pytest")]
    rllib = [line for line in lines if line.startswith(".venv-rllib/bin/python -m pytest")]
    assert any(line.endswith("--ignore=tests/test_rllib.py") for line in main), lines
    assert rllib == [".venv-rllib/bin/python -m pytest tests/test_rllib.py"], lines
    # each venv's install: torch first from its pinned CPU build, then the project with that venv's extras
    installs = [line for line in lines if "pip install" in line]
    assert any(line.endswith('-e ".[dev,bsk]"') for line in installs) and any(line.endswith('-e ".[rllib,test]"') for line in installs)
    for venv in (".venv/", ".venv-rllib/"):
        mine = [line for line in installs if line.startswith(venv)]
        assert "torch==2.13.0" in mine[1] and "-e" in mine[2], mine  # after pip's own upgrade


def test_the_wheel_builds_without_warnings_with_the_licence_and_the_hyperparameter_files(tmp_path: Path):
    pytest.importorskip("setuptools", minversion="77")  # project.license as an SPDX string
    assert PROJECT["license"] == "ISC" and PROJECT["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("ISC License") and "Copyright (c) the AttitudeGym authors" in text
    src = tmp_path / "src"  # a copy: an in-tree build would leave build/ and *.egg-info in the checkout
    for name in ("pyproject.toml", "README.md", "LICENSE", "train.py"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, src / name)
    for package in ("envs", "guidance", "agents"):
        shutil.copytree(ROOT / package, src / package, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    cmd = [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "dist"), str(src)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    log = out.stdout + out.stderr
    assert "would be ignored" not in log and "BuildBackendWarning" not in log and "SetuptoolsDeprecationWarning" not in log
    (wheel,) = (tmp_path / "dist").glob("attitude_gym-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert {f"agents/hyperparams/{a}.yml" for a in ("ppo", "sac", "td3", "a2c", "residual")} <= set(names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: ISC" in metadata
    assert not any(n.startswith("tests/") for n in names)
