"""A run's config (``config.yml``): the typed :class:`RunConfig` and its seed sets (:class:`RunSeeds`).

``config.yml`` is what a run folder is: the env, the algorithm and its hyperparameters (rl-zoo3's
schema, ``agents.runs.hyperparams``), the seeds, the schedule and how it was made. It is read once,
checked (:meth:`RunConfig.from_dict`: a bad file is a :class:`agents.runs.files.RunFolderError`
naming it, what is wrong and what to do) and then used as a frozen, typed record; :meth:`RunConfig.as_dict`
writes it back with the same keys, in the same order, under the names it was read with (older
folders say ``pd_tuning`` for ``baseline_tuning``, and for the seeds' ``tuning``), and keys it does
not know (``evaluated_model`` of an evaluation) are kept.

Seeds (:class:`RunSeeds`): the training envs, the ``EvalCallback`` env and the classical
baselines' gain search use one contiguous training-side block starting at ``seed``; the final
comparison uses the held-out seeds ``10_000_000 + k``. :meth:`RunSeeds.check`
asserts that the sets are disjoint.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from attitude_gym.agents.control.residual import ResidualConfig
from attitude_gym.agents.runs.files import RunFolderError, load_yaml

__all__ = ["CONFIG_KEYS", "HELD_OUT_BASE", "KINDS", "RunConfig", "RunSeeds", "read_config"]

#: first held-out evaluation seed; every training-side seed is below it.
HELD_OUT_BASE = 10_000_000
#: the agent kinds: residual RL on a tuned classical law (``agents.control.residual``) or pure RL
KINDS = ("residual", "pure")
#: the keys every run config has (``kind`` and ``residual`` are checked when present)
CONFIG_KEYS = ("algo", "env_id", "env_kwargs", "seeds", "n_timesteps", "n_envs", "hyperparams")
#: the tuning mode of the classical baselines in a run's config, and its name in older folders
BASELINE_TUNING, BASELINE_TUNING_ALIASES = "baseline_tuning", ("pd_tuning",)


@dataclass(frozen=True)
class RunSeeds:
    """The seed sets of a run; the first three are training-side, ``held_out`` is for the final comparison only.

    ``tuning`` are the seeds of the classical baselines' gain search (PD and steering); run
    folders from before the steering baseline call them ``pd_tuning``, which still reads.
    """

    train: tuple[int, ...]
    eval_callback: tuple[int, ...]
    tuning: tuple[int, ...]
    held_out: tuple[int, ...]

    @classmethod
    def make(cls, seed: int, n_envs: int, n_callback: int, n_tuning: int, n_held_out: int) -> RunSeeds:
        """Training block ``seed, seed + 1, ...`` (train envs, EvalCallback env, baseline tuning); held out ``10_000_000 + k``."""
        a, b, c = seed + n_envs, seed + n_envs + n_callback, seed + n_envs + n_callback + n_tuning
        seeds = cls(tuple(range(seed, a)), tuple(range(a, b)), tuple(range(b, c)), tuple(range(HELD_OUT_BASE, HELD_OUT_BASE + n_held_out)))
        seeds.check()
        return seeds

    @classmethod
    def from_config(cls, seeds: dict[str, Any], n_held_out: int | None = None) -> RunSeeds:
        """The recorded seeds (``tuning`` or its old name ``pd_tuning``); ``n_held_out`` replaces the held-out set by ``10_000_000 + k``."""
        held = seeds["held_out"] if n_held_out is None else range(HELD_OUT_BASE, HELD_OUT_BASE + n_held_out)
        tuning = seeds["tuning"] if "tuning" in seeds else seeds["pd_tuning"]
        train, callback = (tuple(int(s) for s in seeds[k]) for k in ("train", "eval_callback"))
        out = cls(train, callback, tuple(int(s) for s in tuning), tuple(int(s) for s in held))
        out.check()
        return out

    @property
    def pd_tuning(self) -> tuple[int, ...]:
        """The old name of :attr:`tuning` (kept for older scripts)."""
        return self.tuning

    def with_held_out(self, n_held_out: int | None) -> RunSeeds:
        """These seeds with the held-out set ``10_000_000 + k`` of ``n_held_out`` seeds (None: unchanged)."""
        return self if n_held_out is None else RunSeeds.from_config(self.as_dict(), n_held_out)

    def check(self) -> None:
        """Assert the four sets are pairwise disjoint and the training side lies below the held-out base."""
        sets = {k: set(v) for k, v in asdict(self).items()}
        for i, (ka, a) in enumerate(sets.items()):
            for kb, b in list(sets.items())[i + 1 :]:
                assert not a & b, f"seed sets {ka} and {kb} overlap: {sorted(a & b)[:5]}"
        training = sets["train"] | sets["eval_callback"] | sets["tuning"]
        assert all(0 <= s < HELD_OUT_BASE for s in training), f"training-side seeds must lie in [0, {HELD_OUT_BASE})"
        assert all(s >= HELD_OUT_BASE for s in sets["held_out"]), f"held-out seeds must be >= {HELD_OUT_BASE}"

    def as_dict(self, tuning_key: str = "tuning") -> dict[str, list[int]]:
        """JSON/YAML form (the tuning seeds under ``tuning_key``: ``pd_tuning`` in older folders)."""
        return {(tuning_key if k == "tuning" else k): list(v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class RunConfig:
    """A run's ``config.yml``, checked and typed; the fields in the file's order (see the module docstring).

    The mappings (``env_kwargs``, ``hyperparams``, ``residual``) are the file's, not to be changed.
    """

    algo: str
    env_id: str
    env_kwargs: dict[str, Any]
    seeds: RunSeeds
    n_timesteps: int
    n_envs: int
    hyperparams: dict[str, Any]
    kind: str = "pure"
    #: the residual settings as the file holds them (:attr:`residual_settings` is the checked object); None for a pure run
    residual: dict[str, Any] | None = None
    seed: int = 0
    hyperparams_source: str | None = None
    #: the training engine (a name of ``agents.runs.backend.BACKENDS``); None: the default (``backend.DEFAULT_BACKEND``)
    backend: str | None = None
    env_runners: int | None = None
    eval_freq: int = 50_000
    eval_episodes: int | None = None
    eval_callback_episodes: int | None = None
    save_freq: int = 100_000
    #: ``"grid"`` or ``"rule"``: the gains of both classical baselines
    baseline_tuning: str = "grid"
    tensorboard_log: str | None = None
    command: str | None = None
    run_folder: str | None = None
    created: str | None = None
    #: keys this class does not know (an evaluation's ``evaluated_model``, ...), written back after the others
    extra: dict[str, Any] = field(default_factory=dict)
    #: the names the file used: ``baseline_tuning`` or ``pd_tuning``, and the seeds' ``tuning`` or ``pd_tuning``
    baseline_tuning_key: str = BASELINE_TUNING
    seeds_tuning_key: str = "tuning"

    @property
    def residual_settings(self) -> ResidualConfig | None:
        """The residual agent's settings (``agents.control.residual.ResidualConfig``), None for a pure run."""
        return ResidualConfig.from_dict(self.residual) if self.kind == "residual" and self.residual is not None else None

    @classmethod
    def from_dict(cls, cfg: Any, file: str | Path = "config.yml") -> RunConfig:
        """The config ``cfg`` (a parsed ``config.yml``) if train.py can use it; else :class:`RunFolderError` naming ``file``."""
        fix = "restore it from a copy, or start a new run"
        if not isinstance(cfg, dict):
            raise RunFolderError(f"{file}: not a run config (a YAML mapping), got {type(cfg).__name__} {str(cfg)[:40]!r}; {fix}.")
        if missing := [k for k in CONFIG_KEYS if k not in cfg]:
            raise RunFolderError(f"{file}: lacks {', '.join(missing)}; {fix}.")
        import gymnasium as gym

        from attitude_gym import envs  # noqa: F401  (registers the AttitudeGym ids)

        if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in gym.registry:
            raise RunFolderError(f"{file}: env_id {cfg['env_id']!r} is not a registered env id; {fix}.")
        if not isinstance(cfg["env_kwargs"], dict | None) or not isinstance(cfg["hyperparams"], dict):
            raise RunFolderError(f"{file}: env_kwargs and hyperparams must be mappings; {fix}.")
        for key in ("n_timesteps", "n_envs"):
            if isinstance(cfg[key], bool) or not isinstance(cfg[key], int) or cfg[key] < 1:
                raise RunFolderError(f"{file}: {key} must be a positive integer, got {cfg[key]!r}; {fix}.")
        try:
            seeds = RunSeeds.from_config(cfg["seeds"])
        except (AssertionError, KeyError, TypeError, ValueError) as exc:
            raise RunFolderError(f"{file}: bad seeds ({type(exc).__name__}: {exc}); {fix}.") from None
        kind = cfg.get("kind", "pure")
        if kind not in KINDS:
            raise RunFolderError(f"{file}: kind must be 'residual' or 'pure', got {kind!r}; {fix}.")
        if kind == "residual":
            if not isinstance(cfg.get("residual"), dict):
                got = cfg.get("residual")
                raise RunFolderError(f"{file}: kind is residual but residual is {got!r}, not the mapping of its settings; {fix}.")
            try:
                ResidualConfig.from_dict(cfg["residual"])
            except (TypeError, ValueError) as exc:
                raise RunFolderError(f"{file}: bad residual settings: {exc}; {fix}.") from None
        tuning_key = next((k for k in (BASELINE_TUNING, *BASELINE_TUNING_ALIASES) if k in cfg), BASELINE_TUNING)
        known = {f for f in cls.__dataclass_fields__ if f not in ("extra", "baseline_tuning_key", "seeds_tuning_key")}
        optional = {k: cfg[k] for k in known - {"seeds", "env_kwargs", "baseline_tuning", "backend"} if k in cfg}
        return cls(
            **optional,
            env_kwargs=dict(cfg["env_kwargs"] or {}),
            seeds=seeds,
            baseline_tuning=str(cfg.get(tuning_key, "grid")),
            backend=None if cfg.get("backend") is None else str(cfg["backend"]),
            extra={k: v for k, v in cfg.items() if k not in known and k not in BASELINE_TUNING_ALIASES},
            baseline_tuning_key=tuning_key,
            seeds_tuning_key="tuning" if "tuning" in cfg["seeds"] else "pd_tuning",
        )

    def as_dict(self) -> dict[str, Any]:
        """The ``config.yml`` mapping: the keys a new run writes, in order, then :attr:`extra`.

        ``residual`` only for a residual run, ``backend`` and ``env_runners`` only when the run names a backend.
        """
        out: dict[str, Any] = {"algo": self.algo, "kind": self.kind}
        if self.kind == "residual":
            out["residual"] = self.residual
        out |= {
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "seed": self.seed,
            "n_timesteps": self.n_timesteps,
            "n_envs": self.n_envs,
            "hyperparams": self.hyperparams,
            "hyperparams_source": self.hyperparams_source,
        }
        if self.backend is not None:
            out |= {"backend": self.backend, "env_runners": self.env_runners}
        out |= {
            "eval_freq": self.eval_freq,
            "eval_episodes": self.eval_episodes,
            "eval_callback_episodes": self.eval_callback_episodes,
            "save_freq": self.save_freq,
            self.baseline_tuning_key: self.baseline_tuning,
            "tensorboard_log": self.tensorboard_log,
            "seeds": self.seeds.as_dict(self.seeds_tuning_key),
            "command": self.command,
            "run_folder": self.run_folder,
            "created": self.created,
        }
        return out | self.extra

    def to_yaml(self) -> str:
        """:meth:`as_dict` as YAML text, in order."""
        return yaml.safe_dump(self.as_dict(), sort_keys=False)


def read_config(run_dir: str | Path) -> RunConfig:
    """``config.yml`` of a run folder (or of a pretrained-model folder), checked; :class:`RunFolderError` if bad."""
    file = Path(run_dir) / "config.yml"
    if not file.is_file():
        raise RunFolderError(f"{run_dir} has no config.yml; give a run folder written by train.py (or a model inside one).")
    try:
        cfg = load_yaml(file.read_text(), str(file))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        reason = str(exc).replace("\n", " ")
        raise RunFolderError(f"{file} is unreadable ({type(exc).__name__}: {reason}); restore it from a copy or start a new run.") from None
    return RunConfig.from_dict(cfg, file)
