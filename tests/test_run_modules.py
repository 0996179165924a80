"""agents/runs by job: the typed run config reads and writes every committed config.yml, the lock works without fcntl,
and the RLlib backend and the shared run modules load without Stable-Baselines3."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs.config import RunConfig, read_config
from attitude_gym.agents.runs.files import RunFolderError

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted(p for d in ("pretrained", "experiments", "tests") for p in (ROOT / d).rglob("config.yml"))


def _run(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT, check=False)


def test_every_committed_config_reads_and_writes_back_the_same_keys_in_order() -> None:
    assert len(CONFIGS) >= 13 + 30  # the pretrained folders and the experiments' run folders
    for file in CONFIGS:
        doc = yaml.safe_load(file.read_text())
        cfg = read_config(file.parent)
        assert cfg.as_dict() == doc and list(cfg.as_dict()) == list(doc), file
        assert yaml.safe_load(cfg.to_yaml()) == doc


def test_the_typed_config_reads_old_names_and_types_its_fields() -> None:
    old = read_config(ROOT / "pretrained" / "residual_ppo_OrbitAxisSpin-v0")  # pd_tuning for baseline_tuning and the seeds
    assert old.baseline_tuning == "grid" and old.baseline_tuning_key == "pd_tuning" and old.seeds.tuning == tuple(range(24, 40))
    assert old.residual_settings is not None and old.residual_settings.base == "steering" and bk.backend_name(old) == "sb3"
    pure = RunConfig.from_dict({**old.as_dict(), "kind": "pure"})
    assert pure.residual_settings is None and "residual" not in pure.as_dict()
    extra = RunConfig.from_dict({**old.as_dict(), "evaluated_model": "m.zip"})
    assert list(extra.as_dict())[-1] == "evaluated_model"  # a key the class does not know is kept, after the others
    with pytest.raises(RunFolderError, match=r"x\.yml: n_envs must be a positive integer"):
        RunConfig.from_dict({**old.as_dict(), "n_envs": 0}, "x.yml")


SB3_FREE = """
import sys
import attitude_gym.agents.runs as runs
from attitude_gym.agents.runs import backend, baselines, cli, comparison, config, files, hyperparams, legacy, lock, provenance
from attitude_gym.agents.runs import report, rllib, run
hyperparams.load_hyperparams("ppo", "AttitudeGym/OrbitAxisSpin-v0")
rllib.check_model("ppo", hyperparams.load_hyperparams("ppo", "AttitudeGym/OrbitAxisSpin-v0"), "AttitudeGym/OrbitAxisSpin-v0", {}, 0)
print(sorted(m for m in sys.modules if m.split(".")[0] == "stable_baselines3"))
"""


def test_the_rllib_backend_and_the_shared_run_modules_do_not_import_sb3() -> None:
    proc = _run(SB3_FREE)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout
    # the check can fail: the SB3 backend does import it
    proc = _run("import sys; import attitude_gym.agents.runs.sb3_backend; print('stable_baselines3' in sys.modules)")
    assert proc.stdout.strip() == "True", proc.stderr


def test_backend_names_have_one_owner_and_train_offers_them() -> None:
    from attitude_gym import train

    assert bk.DEFAULT_BACKEND == "sb3" and set(bk.BACKENDS) == {"sb3", "rllib"}
    (backend_flag,) = [kwargs for names, kwargs in train.FLAGS if names == ("--backend",)]
    assert backend_flag["choices"] == tuple(bk.BACKENDS)
    assert bk.get("sb3").MODEL == "model.zip" and not bk.get("sb3").MODEL_IS_DIR
    with pytest.raises(ValueError, match="backend must be one of"):
        bk.get("tf-agents")


LOCK_WITHOUT_FCNTL = """
import os, sys, types
sys.modules["fcntl"] = None  # as on Windows: `import fcntl` raises ImportError
import attitude_gym.agents.runs, attitude_gym.agents.runs.run
from attitude_gym.agents.runs.lock import RunFolderBusy, RunLock
calls = []
def locking(fd, mode, nbytes):
    calls.append((mode, os.lseek(fd, 0, os.SEEK_CUR), nbytes))
    if os.environ.get("HELD"):
        raise PermissionError(13, "locked")
msvcrt = types.ModuleType("msvcrt")  # after the imports: the standard library takes a msvcrt module for Windows
msvcrt.locking, msvcrt.LK_NBLCK, msvcrt.LK_UNLCK = locking, 2, 0
sys.modules["msvcrt"] = msvcrt
try:
    with RunLock(sys.argv[1]) as lock:
        text = open(lock.path).read()
except RunFolderBusy as exc:
    print("busy:", exc)
else:
    print(calls, text.startswith(f"pid {os.getpid()}"))
"""


def test_the_lock_imports_and_locks_without_fcntl(tmp_path: Path) -> None:
    """``import attitude_gym.agents.runs`` does not need fcntl; without it the lock is msvcrt's (simulated here), one byte
    past the pid text; a held lock is a clear RunFolderBusy."""
    proc = subprocess.run([sys.executable, "-c", LOCK_WITHOUT_FCNTL, str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[(2, 1048576, 1)] True"
    (tmp_path / "train.lock").write_text("pid 1 on elsewhere")
    held = subprocess.run(
        [sys.executable, "-c", LOCK_WITHOUT_FCNTL, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "HELD": "1"},
    )
    assert "busy:" in held.stdout and "in use by another train.py (pid 1 on elsewhere)" in held.stdout, held.stderr


def test_a_platform_without_either_lock_says_so(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['fcntl'] = None; import attitude_gym.agents.runs.run; sys.modules['msvcrt'] = None\n"
        "from attitude_gym.agents.runs.lock import RunLock\n"
        "with RunLock(sys.argv[1]): pass\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and "has neither fcntl nor msvcrt: train.py cannot lock a run folder" in proc.stderr


def test_one_version_source_for_the_package_the_run_folders_and_the_docs() -> None:
    """``attitude_gym.__version__`` (the installed metadata), pyproject's version and a run's ``versions.json`` agree."""
    import tomllib

    import attitude_gym
    from attitude_gym.agents.runs.provenance import PROJECT_ROOT, versions

    declared = tomllib.loads((PROJECT_ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert attitude_gym.__version__ == declared == versions()["attitude-gym"]
    changelog = (PROJECT_ROOT / "CHANGELOG.md").read_text()
    assert f"## [{declared}]" in changelog, "the CHANGELOG names the released version"
