"""The classical baselines of a run: tuned on the training-side seeds (or a record's gains reused), and their tuning records.

Two baselines, each tuned by the same grid protocol (:mod:`agents.control.tuning`): the MRP PD law
(``"pd"``, Basilisk mrpFeedback) and MRP steering on a rate servo (``"steering"``, Basilisk
mrpSteering + rateServoFullNonlinear). A run folder keeps each baseline's record
(``pd_tuning.json``, ``steering_tuning.json``, nested as :mod:`agents.control.families` says; older
flat records are read too) and reuses it on ``--eval-only`` and ``--resume``; a folder from before
the steering baseline has no ``steering_tuning.json``, and its steering baseline is tuned then (and
said so). ``--baseline-tuning`` (alias ``--pd-tuning``) chooses grid or rule for both.

On a wheel env the report adds the fault-tolerant laws (``agents.control.families.FDI_FAMILIES``: PD and
steering on the L-infinity wheel map inside wheel FDI and reallocation) on the same tuned gains
(:func:`fdi_baselines`); they keep no record of their own.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from attitude_gym.agents.control.families import FDI_FAMILIES, PD, STEERING, ControllerFamily, read_record
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.tuning import grid_search
from attitude_gym.agents.runs.comparison import NAMES
from attitude_gym.agents.runs.config import RunConfig, RunSeeds
from attitude_gym.agents.runs.files import RunFolderError, atomic_write_text

__all__ = [
    "BASELINES",
    "classical_baseline",
    "fdi_baselines",
    "gains_line",
    "load_or_tune",
    "load_or_tune_pd",
    "pd_baseline",
    "read_tuning_file",
    "residual_law",
    "seed_span",
]

#: settling time [s] of the ``--baseline-tuning rule`` PD gains (``agents.control.mrp_feedback.gains_from_settling_time``, damping 0.9)
RULE_SETTLING_TIME = PD.rule["settling_time"]
#: the classical baselines every run is compared with, in report order
BASELINES: tuple[ControllerFamily, ...] = (PD, STEERING)


def classical_baseline(
    family: ControllerFamily,
    env_id: str,
    env_kwargs: dict[str, Any],
    mode: str,
    tuning_seeds: Sequence[int],
    record: dict[str, Any] | None = None,
    progress: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """A classical baseline and its ``{family}_tuning.json`` record (``progress``: a progress bar over the grid).

    Args:
        family: the controller family (``agents.control.families.PD`` or ``agents.control.families.STEERING``).
        env_id: registered env id.
        env_kwargs: env arguments.
        mode: ``"grid"`` (:func:`agents.control.tuning.grid_search` on ``tuning_seeds``, training
            seeds only) or ``"rule"`` (the family's rule design point, no search).
        tuning_seeds: training-side seeds for the grid search.
        record: a previous record (its gains; nested or, from an older folder, flat); reused without searching.
        progress: a progress bar over the grid points (tqdm, stderr).

    The record returned is in the nested form (``agents.control.families.read_record``).
    """
    env = gym.make(env_id, **env_kwargs)
    try:
        if record is not None:
            record = read_record(family, record)
            return family.build(env, record["gains"]), record
        if mode == "grid":
            tuning = grid_search(family, env_id, list(tuning_seeds), env_kwargs, progress=progress)
            return tuning.controller(env), {"mode": "grid", "seeds": list(tuning_seeds), **tuning.as_dict()}
        if mode == "rule":
            gains = family.gains(env.unwrapped, dict(family.rule))
            return family.build(env, gains), {"mode": "rule", "gains": gains, "point": dict(family.rule)}
        raise ValueError(f"{family.name} tuning mode must be 'grid' or 'rule', got {mode!r}.")
    finally:
        env.close()


def pd_baseline(
    env_id: str, env_kwargs: dict[str, Any], mode: str, tuning_seeds: Sequence[int], record: dict[str, Any] | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The PD baseline and its ``pd_tuning.json`` record: :func:`classical_baseline` of ``agents.control.families.PD``."""
    return classical_baseline(PD, env_id, env_kwargs, mode, tuning_seeds, record)


def fdi_baselines(env_id: str, env_kwargs: dict[str, Any], records: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The FDI + L-infinity laws on the gains of their base's record (``records[name]``, nested); ``{}`` off wheels."""
    env = gym.make(env_id, **env_kwargs)
    try:
        if getattr(env.unwrapped, "actuator", "torque") != "wheels":
            return {}
        return {f.name: f.build(env, records[f.gains_of or f.name]["gains"]) for f in FDI_FAMILIES.values()}
    finally:
        env.close()


def seed_span(seeds: Sequence[int]) -> str:
    """``first .. last (n seeds)``, or ``none``."""
    s = list(seeds)
    return f"{s[0]} .. {s[-1]} ({len(s)} seeds)" if s else "none"


#: the gains a record of each family must hold (finite numbers; steering's ``integral_limit`` may be null)
REQUIRED_GAINS = {"pd": ("K", "P"), "steering": ("K1", "omega_max", "P")}


def read_tuning_file(family: ControllerFamily, file: Path) -> dict[str, Any]:
    """The tuning record in ``file`` (nested form), checked; :class:`agents.runs.files.RunFolderError` naming what is wrong."""
    fix = f"delete it to tune the {NAMES[family.name]} baseline again, or restore it from a copy"
    try:
        record = json.loads(file.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise RunFolderError(f"{file} is unreadable ({type(exc).__name__}: {exc}); {fix}.") from None
    if not isinstance(record, dict):
        raise RunFolderError(f"{file}: not a tuning record (a JSON object), got {type(record).__name__}; {fix}.")
    try:
        record = read_record(family, record)
    except (TypeError, ValueError) as exc:
        raise RunFolderError(f"{file}: not a tuning record ({exc}); {fix}.") from None
    gains = record["gains"]
    if missing := [k for k in REQUIRED_GAINS[family.name] if k not in gains]:
        raise RunFolderError(f"{file}: its gains lack {', '.join(missing)}; {fix}.")
    for key, value in gains.items():
        ok = value is None and key == "integral_limit"
        if not ok and (isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value)):
            raise RunFolderError(f"{file}: gain {key} must be a finite number, got {value!r}; {fix}.")
    return record


def load_or_tune(
    family: ControllerFamily,
    src: Path,
    out: Path | None,
    cfg: RunConfig,
    seeds: RunSeeds,
    mode: str | None = None,
    progress: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """A run's classical baseline: the gains in ``src/{family}_tuning.json`` if present (and ``mode`` is None), else tuned.

    Tuning uses ``mode`` (default: the config's ``baseline_tuning``, which the ``--baseline-tuning`` flag sets
    for every classical baseline) on the training-side seeds ``seeds.tuning``; the record is
    written to ``out/{family}_tuning.json`` unless ``out`` is None. A run folder made before a
    baseline existed has no record of it: the baseline is tuned then, and the printout says so.
    """
    rec_file = src / f"{family.name}_tuning.json"
    record = read_tuning_file(family, rec_file) if rec_file.is_file() and mode is None else None
    mode = mode or cfg.baseline_tuning
    how = f"gains from {rec_file}" if record else f"{mode} (search on training seeds {seed_span(seeds.tuning)})" if mode == "grid" else mode
    if record is None and not rec_file.is_file() and (src / "metrics.json").is_file():  # evaluated before, without it
        how += f"; {src} has no {rec_file.name} (evaluated before this baseline existed), so it is tuned now"
    print(f"{NAMES[family.name]} baseline: {how}")
    try:
        controller, record = classical_baseline(family, cfg.env_id, cfg.env_kwargs, mode, seeds.tuning, record, progress)
    except (TypeError, ValueError) as exc:
        if record is None:
            raise
        raise RunFolderError(f"{rec_file}: its gains make no {NAMES[family.name]} law ({exc}); delete it to tune again.") from None
    if out is not None:
        atomic_write_text(out / rec_file.name, json.dumps(record, indent=2) + "\n")
    return controller, record


def residual_law(
    src: Path,
    out: Path | None,
    cfg: RunConfig,
    seeds: RunSeeds,
    trained: dict[str, Any] | None = None,
    progress: bool = False,
    record: dict[str, Any] | None = None,
) -> Any:
    """The law a residual run's actions are added to, before its integral gain (``ResidualConfig.base_law``).

    The run's tuned PD or steering (``trained[name]`` when the caller has it, else :func:`load_or_tune` from ``src``,
    written to ``out``); for a fault-tolerant base (``pd_fdi``, ``steering_fdi``) the FDI + L-infinity law on the gains
    of that record (``record``, when the caller has read it already), built on the run's env (its control period,
    wheel limits and control delay).
    """
    settings = cfg.residual_settings
    if settings is None:
        raise ValueError(f"{src}: the run is not a residual one (kind {cfg.kind!r}); it has no base law.")
    family = settings.family
    if not settings.fault_tolerant:
        if trained and family.name in trained:
            return trained[family.name]
        return load_or_tune(family, src, out, cfg, seeds, progress=progress)[0]
    if record is None:
        _, record = load_or_tune(family, src, out, cfg, seeds, progress=progress)
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    try:
        return settings.controller(env, record["gains"])
    finally:
        env.close()


def load_or_tune_pd(
    src: Path, out: Path | None, cfg: RunConfig, seeds: RunSeeds, pd_mode: str | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The run's PD baseline (``pd_tuning.json``): :func:`load_or_tune` of ``agents.control.families.PD``."""
    return load_or_tune(PD, src, out, cfg, seeds, pd_mode)


def gains_line(name: str, record: dict[str, Any]) -> str:
    """How a baseline's gains came about, for the report (``record`` nested, as :func:`classical_baseline` returns it)."""
    if name in FDI_FAMILIES:
        base = FDI_FAMILIES[name].gains_of or name
        return f"- {NAMES[name]}: the {NAMES[base]} gains on the L-infinity wheel map, with wheel FDI and reallocation"
    mode, g = record.get("mode", "given"), record["gains"]
    if name == "pd":
        line = f"- PD, {mode} gains: K = {g['K']:.6g} N m, P = {g['P']:.6g} N m s"
    else:
        limit = g.get("integral_limit")
        line = (
            f"- steering, {mode} gains: K1 = {g['K1']:.6g} rad/s, K3 = {g.get('K3', 0.0):.6g} rad/s, "
            f"omega_max = {math.degrees(g['omega_max']):.6g} deg/s, P = {g['P']:.6g} N m s, "
            f"Ki = {g.get('Ki', 0.0):.6g} N m, integral limit {'none' if limit is None else f'{limit:.6g} rad'}"
        )
    point = [f"{_AXIS_LABELS[k][0]} {'none' if v is None else f'{v:g}{_AXIS_LABELS[k][1]}'}" for k, v in record.get("point", {}).items()]
    return line + (f" ({', '.join(point)})" if point else "")


#: design parameter -> (label, unit) in the report
_AXIS_LABELS = {
    "settling_time": ("settling time", " s"),
    "damping_ratio": ("damping ratio", ""),
    "omega_max_deg": ("rate limit", " deg/s"),
    "integral_time": ("integral time", " s"),
}
