"""Packaging (issue 20): an env-only base install, the [train] extra, RLlib in its own venv, the licence, a clean wheel build,
and one top-level import name (attitude_gym) that installs beside PyPI's envs, agents and guidance."""

from __future__ import annotations

import os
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


# everything `attitude_gym.envs` / `attitude_gym.guidance` must not need (the training stack, rendering, RLlib)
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


def _build_wheel(tmp_path: Path) -> tuple[Path, str]:
    """A wheel built from a copy of the checkout (an in-tree build would leave build/ and *.egg-info), and pip's log."""
    src = tmp_path / "src"
    for name in ("pyproject.toml", "README.md", "LICENSE", "train.py"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc")
    for package in ("envs", "guidance", "agents"):
        shutil.copytree(ROOT / package, src / package, ignore=ignore)
    shutil.copytree(ROOT / "attitude_gym", src / "attitude_gym", symlinks=True, ignore=ignore)  # its links, as committed
    cmd = [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "--no-build-isolation", "-w", str(tmp_path / "dist"), str(src)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("attitude_gym-*.whl")
    return wheel, out.stdout + out.stderr


def test_the_wheel_builds_without_warnings_with_the_licence_and_the_hyperparameter_files(tmp_path: Path):
    pytest.importorskip("setuptools", minversion="77")  # project.license as an SPDX string
    assert PROJECT["license"] == "ISC" and PROJECT["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("ISC License") and "Copyright (c) the AttitudeGym authors" in text
    wheel, log = _build_wheel(tmp_path)
    assert "would be ignored" not in log and "BuildBackendWarning" not in log and "SetuptoolsDeprecationWarning" not in log
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert {f"attitude_gym/agents/hyperparams/{a}.yml" for a in ("ppo", "sac", "td3", "a2c", "residual")} <= set(names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "License-Expression: ISC" in metadata
    assert not any(n.startswith("tests/") for n in names)


def test_the_wheel_installs_one_top_level_name_with_real_files(tmp_path: Path):
    """Issue 20: the wheel's only import name is attitude_gym (PyPI's envs, agents, guidance install the old ones), its
    linked subpackages are real files, train.py ships as attitude_gym.train with the attitude-gym-train script."""
    pytest.importorskip("setuptools", minversion="77")
    wheel, _ = _build_wheel(tmp_path)
    with zipfile.ZipFile(wheel) as z:
        infos = z.infolist()
        entry_points = z.read(next(i.filename for i in infos if i.filename.endswith(".dist-info/entry_points.txt"))).decode()
    names = {i.filename for i in infos}
    assert {n.split("/")[0] for n in names} == {"attitude_gym", wheel.name.split("-py")[0] + ".dist-info"}
    assert not [i.filename for i in infos if (i.external_attr >> 16) & 0o170000 == 0o120000]  # no symlink in the zip
    for package in ("", "envs/", "guidance/", "agents/", "basilisk/"):
        assert f"attitude_gym/{package}__init__.py" in names and f"attitude_gym/{package}py.typed" in names
    modules = {n for n in names if n.endswith(".py")}
    expected = {f"attitude_gym/{p.relative_to(ROOT)}" for d in ("envs", "guidance", "agents") for p in (ROOT / d).rglob("*.py")}
    expected |= {str(p.relative_to(ROOT)) for p in (ROOT / "attitude_gym" / "basilisk").glob("*.py")}  # a real directory
    assert expected | {"attitude_gym/__init__.py", "attitude_gym/train.py"} == modules
    assert "attitude-gym-train = attitude_gym.train:main" in entry_points


def _fake_packages(root: Path) -> Path:
    """Top-level envs, agents and guidance as PyPI's packages of those names would install them (nothing of ours)."""
    for name in ("envs", "agents", "guidance"):
        (root / name).mkdir(parents=True)
        (root / name / "__init__.py").write_text(f"FAKE = {name!r}\n")
    return root


def test_attitude_gym_works_beside_colliding_envs_agents_and_guidance(tmp_path: Path):
    """Issue 20: with other envs, agents and guidance packages first on the path (as after ``pip install envs agents
    guidance``), attitude_gym's envs register and step, its agents and CLI import, and the other packages stay theirs."""
    fake = _fake_packages(tmp_path / "site")
    code = """
import sys
import gymnasium as gym, numpy as np
import envs, agents, guidance  # the other packages
assert (envs.FAKE, agents.FAKE, guidance.FAKE) == ("envs", "agents", "guidance")
import attitude_gym.envs
for env_id in ("AttitudeGym/OrbitAxisSpin-v0", "attitude_gym.envs:AttitudeGym/OpNavPoint-v0"):
    env = gym.make(env_id)
    env.reset(seed=0)
    for _ in range(5):
        obs, reward, *_ = env.step(np.zeros(3, dtype=np.float32))
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
from attitude_gym.agents import MRPFeedback
from attitude_gym.agents.evaluation import rollout
pd = MRPFeedback.from_env(gym.make("AttitudeGym/OrbitAxisSpin-v0"))
ro = rollout(pd, "AttitudeGym/OrbitAxisSpin-v0", seeds=[0, 1], env_kwargs={"max_episode_steps": 20})
assert ro.reward.shape == (20, 2) and np.all(np.isfinite(ro.reward)), ro.reward.shape
from attitude_gym import train
args = train.parse_args(["-n", "512", "--env", "attitude_gym.envs:AttitudeGym/OrbitAxisSpin-v0"])
assert args.env == "AttitudeGym/OrbitAxisSpin-v0", args.env
for name in ("envs", "agents", "guidance"):
    assert sys.modules[name].FAKE == name, name
ours = [m for m, mod in sys.modules.items() if m.startswith("attitude_gym") and getattr(mod, "__file__", None)]
assert ours and not [m for m in ours if sys.modules[m].__file__.startswith(sys.argv[1])], ours
print("ok")
"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(fake), str(ROOT)])}
    out = subprocess.run([sys.executable, "-c", code, str(fake)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]


def test_a_pre_rename_pickle_loads_and_leaves_no_old_name_behind(monkeypatch: pytest.MonkeyPatch):
    """A model.zip pickles its schedule as ``agents.sb3_agents.LinearSchedule`` (before the split of agents/),
    ``agents.runs.sb3.LinearSchedule`` (before attitude_gym) or ``attitude_gym.agents.runs.sb3.LinearSchedule`` (before the
    SB3 backend's rename); all load, and an installed ``envs`` already imported is the one ``sys.modules`` holds afterwards,
    with no ``agents``, ``guidance`` or renamed module left behind."""
    pytest.importorskip("stable_baselines3")
    import pickle
    import types

    from attitude_gym.agents.runs import sb3_backend as sb3
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.legacy import old_module_names
    from attitude_gym.envs.core import AttitudeCore

    theirs = types.ModuleType("envs")
    for name in [n for n in sys.modules if n.split(".")[0] in ("envs", "agents", "guidance")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "envs", theirs)
    for folder, old in (
        ("residual_ppo_OpNavPoint-v0", b"agents.sb3_agents"),  # the path as saved
        ("residual_ppo_OrbitAxisSpinWheels-v0", b"agents.runs.sb3"),
    ):
        with zipfile.ZipFile(ROOT / "pretrained" / folder / "model.zip") as z:
            assert old in z.read("data")  # the schedule's module path, as saved
        model, policy = sb3.load_policy(ROOT / "pretrained" / folder / "model.zip", read_config(ROOT / "pretrained" / folder))
        assert type(model.lr_schedule.value_schedule) is sb3.LinearSchedule and policy.obs_rms is not None
    with old_module_names():
        assert pickle.loads(b"cenvs.core\nAttitudeCore\n.") is AttitudeCore  # a pickle naming envs.core
        assert pickle.loads(b"cattitude_gym.agents.runs.sb3\nLinearSchedule\n.") is sb3.LinearSchedule  # before the rename
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(b"cenvs.core\nAttitudeCore\n.")  # outside a load: their envs, no core
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(b"cattitude_gym.agents.runs.sb3\nLinearSchedule\n.")  # outside a load: the old name is gone
    assert "attitude_gym.agents.runs.sb3" not in sys.modules
    assert sys.modules["envs"] is theirs
    assert not [n for n in sys.modules if n.split(".")[0] in ("agents", "guidance") or n.startswith("envs.")]
