"""The project's files as third-party tools use them: rl-zoo3 and Optuna, gymnasium's checker headless,
pickling, worker processes that never import ``envs``, and the env classes' signatures."""

from __future__ import annotations

import copy
import importlib.util
import inspect
import os
import pickle
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from torch import nn, optim

from attitude_gym import envs
from attitude_gym.agents.runs import hyperparams
from attitude_gym.agents.runs.hyperparams import HYPERPARAMS_DIR, load_hyperparams
from attitude_gym.agents.runs.sb3_backend import ALGOS, _algo_kwargs, build_model, make_training_env
from attitude_gym.envs.opnav_point_env import OpNavPointCore
from attitude_gym.envs.orbit_axis_spin_env import OrbitAxisSpinCore

ROOT = Path(__file__).resolve().parents[1]
ORBIT, POINT = envs.ENV_IDS[:2]


# ------------------------------------------------------------- 1. rl-zoo3 hyperparameter files
def test_parse_kwargs_accepts_the_zoo_forms() -> None:
    text = "dict(net_arch=dict(pi=[64, 64], vf=(32,)), activation_fn=nn.Tanh, log_std_init=-1.5, ortho_init=False, x=None)"
    assert hyperparams.parse_kwargs(text) == {
        "net_arch": {"pi": [64, 64], "vf": (32,)},
        "activation_fn": "nn.Tanh",
        "log_std_init": -1.5,
        "ortho_init": False,
        "x": None,
    }
    assert hyperparams.parse_kwargs("{'optimizer_class': th.optim.Adam, 'optimizer_kwargs': dict(eps=1e-5)}") == {
        "optimizer_class": "th.optim.Adam",
        "optimizer_kwargs": {"eps": 1e-5},
    }
    assert hyperparams.parse_kwargs({"net_arch": [8]}) == {"net_arch": [8]} and hyperparams.parse_kwargs(None) == {}


@pytest.mark.parametrize(
    ("text", "refused"),
    [
        ("__import__('os').system('echo hi')", "__import__"),
        ("dict(activation_fn=os.system)", "'os.system'"),
        ("dict(net_arch=nn.Tanh)", "'nn.Tanh' (given to 'net_arch')"),
        ("dict(net_arch=[64] * 2)", "[64] * 2"),
        ("dict(**other)", "unpacking"),
        ("dict(a=(lambda: 1)())", "lambda"),
        ("dict(net_arch=[64, 64]", "not valid Python"),
        ("list(x=1)", "list(x=1)"),
    ],
)
def test_parse_kwargs_refuses_code_and_names_what_it_refused(text: str, refused: str) -> None:
    with pytest.raises(ValueError, match=re.escape(refused)):
        hyperparams.parse_kwargs(text)


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_committed_files_are_zoo_strings_that_the_project_builds(algo: str) -> None:
    import yaml

    raw = yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text())
    for env_id in envs.ENV_IDS:
        assert isinstance(raw[env_id]["policy_kwargs"], str) and raw[env_id]["policy_kwargs"].startswith("dict(")
    hp = load_hyperparams(algo, ORBIT)
    assert isinstance(hp["policy_kwargs"], dict)  # YAML-safe: a run folder's config.yml stores it as is
    yaml.safe_dump(hp)
    kwargs = _algo_kwargs(algo, hp, 3)["policy_kwargs"]
    assert kwargs["activation_fn"] is (nn.Tanh if algo in ("ppo", "a2c", "ppo_lstm") else nn.ReLU)


def test_project_loader_keeps_the_mapping_form_of_older_run_folders(tmp_path: Path) -> None:
    import yaml

    for folder in sorted((ROOT / "pretrained").glob("*/config.yml")):
        hp = yaml.safe_load(folder.read_text())["hyperparams"]
        assert _algo_kwargs("ppo", hp, 3)["policy_kwargs"]["activation_fn"] is nn.Tanh
    hp = {**load_hyperparams("ppo", ORBIT), "n_steps": 16, "batch_size": 32, "n_epochs": 1}
    hp["policy_kwargs"] = "dict(net_arch=[8], activation_fn=nn.ELU, optimizer_class=th.optim.AdamW)"  # a flat zoo-string override
    env = make_training_env(ORBIT, 2, seed=0)
    model = build_model("ppo", env, hp, seed=0)
    assert model.policy.activation_fn is nn.ELU and isinstance(model.policy.optimizer, optim.AdamW)
    with pytest.raises(ValueError, match=r"activation_fn must be one of"):
        build_model("ppo", env, {**hp, "policy_kwargs": {"activation_fn": "sigmoid"}}, seed=0)
    env.close()


# small settings per algorithm so that each zoo run takes seconds
ZOO_OVERRIDES = {
    "ppo": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
    "a2c": ["n_envs:2", "n_steps:8"],
    "sac": ["n_envs:2", "learning_starts:200", "buffer_size:2000", "batch_size:32"],
    "td3": ["n_envs:2", "learning_starts:200", "buffer_size:2000", "batch_size:32"],
    "ppo_lstm": ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1"],
}
#: where each algorithm's class is (sb3-contrib's RecurrentPPO is the zoo's ppo_lstm)
ZOO_CLASSES = {"ppo_lstm": "sb3_contrib import RecurrentPPO"}


def _zoo(args: list[str], timeout: float = 600) -> subprocess.CompletedProcess[str]:
    # not imported here: importing rl_zoo3 patches gymnasium's TimeLimit for the whole process
    if importlib.util.find_spec("rl_zoo3") is None:
        pytest.skip("rl-zoo3 is not installed (pip install -e '.[dev]')")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--gym-packages", "attitude_gym.envs", "--seed", "0", *args]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(ZOO_OVERRIDES))
def test_rl_zoo3_trains_from_each_committed_file(algo: str, tmp_path: Path) -> None:
    n = 2000 if algo in ("ppo", "a2c", "ppo_lstm") else 1000
    conf = HYPERPARAMS_DIR / f"{algo}.yml"
    run = ["--algo", algo, "--env", ORBIT, "-conf", str(conf), "-n", str(n), "-f", str(tmp_path), "--eval-freq", "-1"]
    out = _zoo([*run, "--hyperparams", *ZOO_OVERRIDES[algo]])
    assert out.returncode == 0, out.stderr[-3000:]
    (model_file,) = tmp_path.glob(f"{algo}/AttitudeGym-OrbitAxisSpin-v0_1/*.zip")
    # loaded in a fresh interpreter: the zoo's pickled schedules import rl_zoo3, which patches gymnasium
    code = (
        f"from {ZOO_CLASSES.get(algo, 'stable_baselines3 import ' + algo.upper())} as A; m = A.load({str(model_file)!r}, device='cpu'); "
        "print(m.num_timesteps, m.policy_kwargs['activation_fn'].__name__, m.policy_kwargs['net_arch'])"
    )
    loaded = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert loaded.returncode == 0, loaded.stderr[-3000:]
    steps, activation, net_arch = loaded.stdout.strip().splitlines()[-1].split(" ", 2)
    expected = hyperparams.parse_kwargs(load_hyperparams(algo, ORBIT)["policy_kwargs"])
    assert int(steps) >= n and activation == expected["activation_fn"].split(".")[-1] and net_arch == str(expected["net_arch"])
    assert "rl_zoo3" not in sys.modules


@pytest.mark.slow
def test_rl_zoo3_optuna_study_on_sqlite(tmp_path: Path) -> None:
    """Two trials of the zoo's A2C sampler (PPO's samples up to 20 epochs of small batches: a minute here)."""
    optuna = pytest.importorskip("optuna")
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    run = ["--algo", "a2c", "--env", ORBIT, "-conf", str(HYPERPARAMS_DIR / "a2c.yml"), "-n", "512", "-f", str(tmp_path)]
    study = ["-optimize", "--n-trials", "2", "--n-jobs", "1", "--sampler", "random", "--pruner", "none", "--n-evaluations", "1"]
    out = _zoo([*run, *study, "--eval-episodes", "1", "--storage", storage, "--study-name", "attitude", "--hyperparams", "n_envs:2"])
    assert out.returncode == 0, out.stderr[-3000:]
    study = optuna.load_study(study_name="attitude", storage=storage)
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert len(complete) == 2 and all(np.isfinite(t.value) and t.value < 0.0 for t in complete)  # returns are negative


# ------------------------------------------------------------- 2. gymnasium's checker, headless
@pytest.mark.slow
def test_check_env_passes_headless_and_human_mode_draws_off_screen() -> None:
    code = textwrap.dedent(
        """
        import warnings
        import gymnasium as gym; from attitude_gym import envs
        from gymnasium.utils.env_checker import check_env
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for env_id in envs.ENV_IDS:
                check_env(gym.make(env_id).unwrapped)
            env = gym.make(envs.ENV_IDS[0], render_mode="human")
            env.reset(seed=0)
            env.step(env.action_space.sample())
            assert env.render() is None
            env.close()
        ours = [w for w in caught if 'render_mode="human" cannot show a window' in str(w.message)]
        assert len(ours) == 1, [str(w.message) for w in caught]
        assert "Agg" in str(ours[0].message) and "rgb_array" in str(ours[0].message)
        print("ok")
        """
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**env, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-3000:]


# ------------------------------------------------------------- 3. pickling after render
@pytest.mark.parametrize("env_id", [ORBIT, POINT])
def test_rgb_array_env_pickles_and_deep_copies_after_render(env_id: str) -> None:
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=3)
    env.step(np.array([0.5, -0.2, 0.1], dtype=np.float32))
    frame = env.render()
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    for twin in copies:
        assert np.array_equal(twin.render(), frame)  # a new renderer, the same picture
    action = np.array([-0.3, 0.4, 0.9], dtype=np.float32)
    obs = env.step(action)[0]
    for twin in copies:
        np.testing.assert_array_equal(twin.step(action)[0], obs)
        assert np.array_equal(twin.render(), env.render())
        twin.close()
    env.close()


def test_vector_env_pickles_after_render() -> None:
    venv = gym.make_vec(ORBIT, num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    venv.reset(seed=0)
    frames = venv.render()
    twin = pickle.loads(pickle.dumps(venv))
    assert all(np.array_equal(a, b) for a, b in zip(twin.render(), frames, strict=True))
    twin.close()
    venv.close()


# ------------------------------------------------------------- 5. workers that never from attitude_gym import envs
@pytest.mark.slow
@pytest.mark.parametrize("start_method", ["spawn", "forkserver"])
def test_subproc_vec_env_with_the_envs_prefix_in_workers_that_never_import_envs(start_method: str) -> None:
    code = textwrap.dedent(
        f"""
        import sys
        import gymnasium as gym
        from stable_baselines3.common.vec_env import SubprocVecEnv

        def make():
            imported_before = "attitude_gym.envs" in sys.modules
            env = gym.make("attitude_gym.envs:{ORBIT}")
            env.unwrapped.imported_before = imported_before
            return env

        if __name__ == "__main__":
            venv = SubprocVecEnv([make, make], start_method="{start_method}")
            obs = venv.reset()
            assert obs.shape == (2, 18), obs.shape
            assert venv.get_attr("imported_before") == [False, False]
            assert "attitude_gym.envs" not in sys.modules
            venv.close()
            print("ok")
        """
    )
    out = _python_file(code)
    assert out.returncode == 0 and "ok" in out.stdout, out.stderr[-3000:]


def _python_file(code: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``code`` as a script file (``forkserver`` and ``spawn`` import a script's main module, not ``-c`` code)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "script.py"
        file.write_text(code)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        return subprocess.run([sys.executable, str(file)], cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout)


def _docs_page(name: str) -> str:
    """A guide page of the documentation site (``docs/guide/<name>.md``), where the README's long sections live."""
    return (ROOT / "docs" / "guide" / f"{name}.md").read_text()


@pytest.mark.slow
def test_docs_subproc_vec_env_example_runs() -> None:
    section = _docs_page("ecosystem")
    (example,) = [b for b in re.findall(r"```python\n(.*?)```", section, re.S) if "SubprocVecEnv" in b]
    assert '"attitude_gym.envs:AttitudeGym/' in example and "import attitude_gym" not in example and "from attitude_gym" not in example
    out = _python_file(example)
    assert out.returncode == 0, out.stderr[-3000:]


# ------------------------------------------------------------- 6. SubprocVecEnv start-up
def test_forked_workers_inherit_numba_started_at_import() -> None:
    """After ``import attitude_gym.envs`` a forked worker's first ``gym.make`` imports nothing of numba (5 s -> 0.5 s for 16 workers)."""
    code = textwrap.dedent(
        """
        import multiprocessing as mp, sys
        import gymnasium as gym; from attitude_gym import envs

        def first_make(queue):
            before = set(sys.modules)
            gym.make("AttitudeGym/OrbitAxisSpin-v0").reset(seed=0)
            queue.put(sorted(m for m in set(sys.modules) - before if m.split(".")[0] in ("numba", "scipy", "llvmlite")))

        if __name__ == "__main__":
            ctx = mp.get_context("fork")
            queue = ctx.Queue()
            worker = ctx.Process(target=first_make, args=(queue,))
            worker.start()
            print("imported in the worker:", queue.get(timeout=120))
            worker.join()
        """
    )
    out = _python_file(code)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "imported in the worker: []" in out.stdout, out.stdout


@pytest.mark.slow
def test_subproc_startup_bench_runs() -> None:
    from bench import subproc_startup

    steps = subproc_startup.startup_steps()
    assert set(steps) == {"import attitude_gym.envs", "first kernel call", "first gym.make", "second gym.make"}
    assert all(0.0 <= v < 120.0 for v in steps.values())
    r = subproc_startup.subproc_startup(ORBIT, 2, "fork")
    assert 0.0 < r["create"] < 120.0 and 0.0 < r["first_reset"] < 120.0


# ------------------------------------------------------------- 7. explicit env arguments
CLASSES = [
    (envs.OrbitAxisSpinEnv, OrbitAxisSpinCore, ["render_mode"]),
    (envs.OrbitAxisSpinVectorEnv, OrbitAxisSpinCore, ["num_envs", "max_episode_steps", "autoreset_mode", "render_mode"]),
    (envs.OpNavPointEnv, OpNavPointCore, ["render_mode"]),
    (envs.OpNavPointVectorEnv, OpNavPointCore, ["num_envs", "max_episode_steps", "autoreset_mode", "render_mode"]),
]


def _core_defaults(core: type) -> dict[str, inspect.Parameter]:
    out: dict[str, inspect.Parameter] = {}
    for klass in [k for k in core.__mro__ if k is not object and "__init__" in vars(k)]:
        for p in inspect.signature(vars(klass)["__init__"]).parameters.values():
            if p.kind is p.KEYWORD_ONLY:
                out.setdefault(p.name, p)
    return out


@pytest.mark.parametrize(("cls", "core", "leading"), CLASSES)
def test_env_classes_show_their_arguments_with_the_cores_defaults(cls: type, core: type, leading: list[str]) -> None:
    params = inspect.signature(cls).parameters
    assert list(params)[: len(leading)] == leading
    assert inspect.signature(cls.__init__).parameters.keys() == {"self", *params}
    expected = _core_defaults(core)
    assert set(params) - set(leading) == set(expected)
    for name, p in expected.items():
        assert params[name].kind is inspect.Parameter.KEYWORD_ONLY and params[name].annotation == p.annotation
        assert np.array_equal(params[name].default, p.default) if p.default is not None else params[name].default is None
    assert "omega_spin" in params if core is OrbitAxisSpinCore else "fov_deg" in params
    assert not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())


def test_a_typo_is_a_type_error_naming_it() -> None:
    with pytest.raises(TypeError, match=r"OrbitAxisSpinEnv\(\) got an unexpected keyword argument 'omega_spn'; did you mean 'omega_spin'"):
        envs.OrbitAxisSpinEnv(omega_spn=0.01)
    with pytest.raises(TypeError, match=r"OpNavPointVectorEnv\(\) got an unexpected keyword argument 'fov'; did you mean 'fov_deg'"):
        gym.make_vec(POINT, num_envs=2, vectorization_mode="vector_entry_point", fov=30.0)
    env = envs.OpNavPointEnv(render_mode=None, fov_deg=60.0, heading_noise_deg=0.0)  # the right names still work
    assert env.core.half_fov == pytest.approx(np.deg2rad(30.0))


# ------------------------------------------------------------- 6. TorchRL (issue 20): every info value a number or an array
def _is_number_or_array(value: object) -> bool:
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "biuf"
    return isinstance(value, bool | int | float | np.bool_ | np.integer | np.floating)


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_every_info_value_is_a_number_or_a_numpy_array(env_id: str) -> None:
    """``info["guidance"]`` was an ``AttGuidMsg``: TorchRL's vector envs failed on it. Now its four fields are info keys."""
    from attitude_gym.guidance.messages import AttGuidMsg

    env = gym.make(env_id)
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    for info in (env.reset(seed=0)[1], env.step(np.zeros(3, dtype=np.float32))[4], vec.reset(seed=0)[1], vec.step(np.zeros((3, 3)))[4]):
        bad = {k: type(v).__name__ for k, v in info.items() if not _is_number_or_array(v)}
        assert not bad, bad
        assert set(AttGuidMsg.FIELDS) <= info.keys() and "guidance" not in info
    # the message is still one call away, equal to the core's
    assert AttGuidMsg.from_info(env.unwrapped.core.info(0)) == env.unwrapped.core.guid[0]
    assert AttGuidMsg.from_info(info) == vec.unwrapped.core.guid
    with pytest.raises(ValueError, match=r"info has no \['sigma_BR'"):
        AttGuidMsg.from_info({"time": 0.0})


@pytest.mark.slow
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_torchrl_gym_env_with_num_envs_rolls_out(env_id: str) -> None:
    """TorchRL's ``GymEnv(id, num_envs=4)`` (a gymnasium AsyncVectorEnv in spawned workers, hence the ``attitude_gym.envs:`` id)."""
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv

    env = GymEnv(f"attitude_gym.envs:{env_id}", num_envs=4)
    try:
        td = env.rollout(5, break_when_any_done=False)
        assert td.batch_size == (4, 5)
        assert td["next", "sigma_BR"].shape == (4, 5, 3) and td["next", "reward"].shape == (4, 5, 1)
        assert bool(td["next", "observation"].isfinite().all())
    finally:
        env.close()


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_torchrl_gym_wrapper_of_the_native_vector_env_rolls_out(env_id: str) -> None:
    """TorchRL's ``GymWrapper(gym.make_vec(...))`` on the batched core (TorchRL needs SAME_STEP autoreset), across resets."""
    pytest.importorskip("torchrl")
    from gymnasium.vector import AutoresetMode
    from torchrl.envs import GymWrapper

    vec = gym.make_vec(
        env_id, num_envs=4, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.SAME_STEP, max_episode_steps=3
    )
    env = GymWrapper(vec)
    try:
        td = env.rollout(8, break_when_any_done=False)
        assert td.batch_size == (4, 8)
        assert td["next", "omega_BR_B"].shape == (4, 8, 3)
        assert int(td["next", "done"].sum()) == 8  # each sub-env's episodes of 3 steps end at steps 3 and 6
        assert bool(td["next", "observation"].isfinite().all())
    finally:
        env.close()


# ------------------------------------------------------------- 7. the SB3 adapter: episode statistics, lazy envs.sb3
def test_sb3_adapter_logs_ep_rew_mean_and_evaluate_policy_does_not_warn() -> None:
    """Issue 20: ``make_sb3_vec_env`` had no VecMonitor: no ``rollout/ep_rew_mean``, and ``evaluate_policy`` warned."""
    import warnings

    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.logger import KVWriter, Logger

    class Recorder(KVWriter):
        """An SB3 logger output that keeps every key it was given."""

        def __init__(self) -> None:
            self.keys: set[str] = set()

        def write(self, key_values: dict, key_excluded: dict, step: int = 0) -> None:
            self.keys |= set(key_values)

        def close(self) -> None:
            pass

    recorder = Recorder()
    venv = envs.sb3.make_sb3_vec_env(ORBIT, 2, seed=0, max_episode_steps=16)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, device="cpu", seed=0)
    model.set_logger(Logger(folder=None, output_formats=[recorder]))
    model.learn(128)
    assert "rollout/ep_rew_mean" in recorder.keys and "rollout/ep_len_mean" in recorder.keys
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mean, _ = evaluate_policy(model, venv, n_eval_episodes=2)
    assert np.isfinite(mean)
    venv.close()


def test_training_envs_have_one_vec_monitor() -> None:
    """The agents' training env gets its VecMonitor from the adapter, not a second one on top."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    from attitude_gym.envs.sb3 import SB3VecEnv

    for kwargs in ({}, {"normalize": True}):
        venv = make_training_env(ORBIT, 2, seed=0, **kwargs)
        layers = [venv]
        while isinstance(layers[-1], VecEnvWrapper):
            layers.append(layers[-1].venv)
        assert sum(isinstance(v, VecMonitor) for v in layers) == 1 and isinstance(layers[-1], SB3VecEnv)
        venv.close()
    assert isinstance(envs.sb3.make_sb3_vec_env(ORBIT, 2, monitor=False), SB3VecEnv)


@pytest.mark.parametrize(
    "code",
    [
        "from attitude_gym import envs; assert not {'stable_baselines3', 'torch'} & set(sys.modules); envs.sb3.make_sb3_vec_env",
        "import attitude_gym.envs.sb3; attitude_gym.envs.sb3.make_sb3_vec_env",
    ],
    ids=["import-envs", "import-envs-sb3"],
)
def test_import_envs_alone_gives_envs_sb3_without_importing_sb3_at_import(code: str) -> None:
    """The README's ``envs.sb3.make_sb3_vec_env`` after ``from attitude_gym import envs``; SB3 (and torch) load on first use only."""
    check = f"import sys; {code}; assert 'stable_baselines3' in sys.modules; print('ok')"
    out = subprocess.run([sys.executable, "-c", check], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
    with pytest.raises(AttributeError, match="has no attribute 'sb4'"):
        envs.sb4  # noqa: B018
