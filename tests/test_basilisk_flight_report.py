"""``python -m attitude_gym.basilisk fly``: a committed run's ``--eval-only`` report flown in Basilisk reproduces it.

The command writes the files ``train.py --eval-only`` writes (the same ``metrics.json`` keys and per-law blocks),
and its per-seed metrics equal the committed folder's ``metrics.json`` within the tolerance that trajectories equal
to ``EPS = 1e-9`` imply (:data:`ATOL`, :data:`RTOL`), on a torque and a wheel folder, two held-out seeds each; the run
folder is left as it was, and bad input is refused before anything is flown.

The tolerance, per metric ``|basilisk - committed| <= ATOL[metric] + RTOL |committed|``:

* the attitude-error metrics [deg] are means or an RMS of the principal angle ``4 atan|sigma_BR|``, whose slope is
  at most 4 per unit of sigma_BR: ``4 (180 / pi) EPS = 2.3e-7 deg``;
* the final rate error [rad/s] is a mean of ``|omega_BR_B|``, slope 1: ``EPS``;
* the settling time, success and the wheel saturation fractions count steps against a threshold: a change of
  ``EPS`` moves them only if a step sits within it of the threshold, so they must be equal;
* the return, the effort and the chatter sum the commands over 300 steps: a state moved by ``EPS`` moves a command
  by the law's gain times ``EPS``, and a float32 action (classical or learned) by one ulp, 6e-8 relative, where an
  observation entry sits on a rounding boundary; ``RTOL = 1e-6`` bounds both with margin (measured: <= 2.3e-7
  relative), the tolerance ``tests/test_pretrained.py`` gives ``--eval-only``'s own reproduction.
"""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from attitude_gym.basilisk.__main__ import main

pytestmark = pytest.mark.basilisk

PRETRAINED = Path(__file__).resolve().parents[1] / "pretrained"
EPS = 1e-9  # the trajectories' equality (tests/test_basilisk_flight.py)
RTOL = 1e-6
ATOL = {
    "final_attitude_error_deg": 4.0 * math.degrees(EPS),
    "steady_state_rms_error_deg": 4.0 * math.degrees(EPS),
    "final_rate_error": EPS,
    "return": 0.0,
    "control_effort": 0.0,
    "chatter": 0.0,
}
EXACT = ("settling_time_s", "success", "wheel_speed_saturation", "wheel_torque_saturation")
SEEDS = (10000000, 10000001)  # the first two of every committed folder's held-out seeds


def _snapshot(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def _structure(doc: dict) -> dict:
    """The keys of a metrics.json document and of each per-law block."""
    out = {"": sorted(doc)}
    for name, entry in doc.items():
        if isinstance(entry, dict) and "per_seed" in entry:
            out[name] = sorted(entry) + sorted(entry["per_seed"])
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", ["residual_ppo_OrbitAxisSpin-v0", "residual_ppo_OpNavPointWheels-v0"])
def test_the_fly_command_reproduces_the_committed_metrics(name, tmp_path):
    from attitude_gym import train

    folder = PRETRAINED / name
    before = _snapshot(folder)
    out = tmp_path / "flown"
    strict = ["--tolerance", "1e-15"] if "Wheels" not in name else []  # the torque folder: exit status 1, the report still written
    status = main(["fly", str(folder), "--seeds", *map(str, SEEDS), "-o", str(out), "--no-progress", *strict])
    assert _snapshot(folder) == before  # nothing in the run folder was written

    # the files and the metrics.json layout of --eval-only on the same seeds (in the env)
    assert train.main(["--eval-only", str(folder), "-f", str(tmp_path / "logs"), "--eval-episodes", str(len(SEEDS)), "--no-progress"]) == 0
    eval_dir = next((tmp_path / "logs" / "eval").rglob("metrics.json")).parent
    written = {p.name for p in out.iterdir()}
    assert written == {p.name for p in eval_dir.iterdir()} | {"trajectories.png", "basilisk.json"}
    assert {"metrics.json", "report.md", "attitude_error.png", "learning_curve.png"} <= written
    assert ("wheels.png" in written) == ("Wheels" in name)
    new = json.loads((out / "metrics.json").read_text())
    assert _structure(new) == _structure(json.loads((eval_dir / "metrics.json").read_text()))
    assert "## Flown in Basilisk" in (out / "report.md").read_text()
    assert (out / "trajectories.png").stat().st_size > 10_000

    # the per-seed metrics of the committed folder, on those seeds
    ref = json.loads((folder / "metrics.json").read_text())
    assert new["seeds"] == list(SEEDS) and ref["seeds"][: len(SEEDS)] == list(SEEDS)
    laws = [n for n, e in ref.items() if isinstance(e, dict) and "per_seed" in e]
    assert {"agent", "pd", "steering"} <= set(laws)
    for law in laws:
        for metric, values in ref[law]["per_seed"].items():
            got, want = np.asarray(new[law]["per_seed"][metric]), np.asarray(values[: len(SEEDS)])
            if metric in EXACT:
                np.testing.assert_array_equal(got, want, err_msg=f"{law} {metric}")
            else:
                np.testing.assert_allclose(got, want, rtol=RTOL, atol=ATOL[metric], err_msg=f"{law} {metric}")

    # every episode against the env's, step by step
    flight = json.loads((out / "basilisk.json").read_text())
    states = flight["largest_state_difference"]
    assert states["sigma_BR"] <= EPS and states["omega_BN_B"] <= EPS, states
    assert states["sigma_BR"] > 0.0  # two simulators' round-off, not the env twice
    worst = max(states["sigma_BR"], states["omega_BN_B"], states["wheel_speeds_over_limit"])
    assert status == (1 if worst > (1e-15 if strict else 1e-6) else 0) == (1 if strict else 0), (status, states)
    assert states["wheel_speeds_over_limit"] <= EPS, states  # one float32 ulp of a command: ~1e-7 rad/s, 2e-10 of the limit
    assert set(flight["trajectory_differences"]) == set(new) & set(flight["trajectory_differences"]) >= set(laws)
    assert len(flight["eval_callback_trajectory_differences"]) == 2  # PD's and steering's EvalCallback lines, flown too
    assert flight["seeds_in_run_folder"] == len(SEEDS)


def test_the_fly_command_refuses_bad_input_before_flying(tmp_path, capsys):
    folder = PRETRAINED / "residual_ppo_OrbitAxisSpin-v0"
    taken = tmp_path / "taken"
    taken.mkdir()
    cases = [
        (["fly", str(tmp_path), "--seeds", "10000000"], "not a run folder"),
        (["fly", str(folder), "-o", str(taken)], "exists; give another -o, or --force"),
        (["fly", str(folder), "-o", str(folder / "basilisk"), "--force"], "inside the run folder"),
        (["fly", str(folder), "-o", str(folder), "--force"], "inside the run folder"),
        (["fly", str(folder), "--seeds", "3", "-o", str(tmp_path / "new")], "--seeds: the report compares on held-out seeds"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        assert message in capsys.readouterr().err, argv
    assert list(taken.iterdir()) == [] and not (tmp_path / "new").exists() and not (folder / "basilisk").exists()
    with pytest.raises(SystemExit):
        main(["fly", str(folder), "--tolerance", "0"])


def test_basilisk_rollout_refuses_reset_options_it_does_not_mirror():
    """The loaded failure level's per-seed options cannot be flown in Basilisk: refused by name, before any flight."""
    from attitude_gym.basilisk.evaluation import basilisk_rollout

    options = {"failed_wheel": np.array([0]), "failure_time": np.array([10.0])}
    with pytest.raises(ValueError, match=r"reset options \['failed_wheel', 'failure_time'\] are not mirrored in Basilisk"):
        basilisk_rollout(lambda obs: np.zeros(4), "AttitudeGym/OrbitAxisSpinWheels-v0", [0], reset_options=options)
