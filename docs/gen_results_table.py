"""The README's headline table and the results pages' targets table, from the committed run folders' ``metrics.json``.

``table()``, one row per default-job policy: the env id, the agent's held-out success rate, its paired return
difference (standard error) against MRP PD and against MRP steering on the same 20 held-out seeds, with the run's
verdict (better beyond two standard errors, or a tie), and how many of the four quality targets it meets against the
best classical law of its run (``agents.runs.comparison.best_law``). ``targets_table()``, one row per committed folder
of ``pretrained/``: the four targets against that best law, judged again from the folder's committed per-seed metrics
(no episode is re-run). ``tests/test_docs.py`` checks that the README and ``docs/results/policies.md`` hold exactly
these tables. Run ``python docs/gen_results_table.py`` to print both.
"""

from __future__ import annotations

import json
from pathlib import Path

from attitude_gym.agents.runs.comparison import NAMES, best_law, comparison_from_document, targets

ROOT = Path(__file__).resolve().parents[1]
#: the default job's folders (``python train.py --env <id>``); the robust and latency folders are on the results pages
FOLDERS = sorted((ROOT / "pretrained").glob("residual_ppo_*"))
#: every committed folder
ALL_FOLDERS = sorted(p for p in (ROOT / "pretrained").glob("*") if (p / "metrics.json").is_file())
_WORDS = {"agent": "agent better", "tie": "tie", "pd": "PD better", "steering": "steering better"}


def _cell(verdict: dict) -> str:
    return f"{verdict['mean_difference']:+.2f} ({verdict['standard_error']:.2f}), {_WORDS[verdict['better']]}"


def best_law_targets(folder: Path) -> tuple[str, dict]:
    """The best classical law of a committed folder's run and the agent's four targets against it, from its ``metrics.json``."""
    cmp = comparison_from_document(json.loads((folder / "metrics.json").read_text()))
    best = best_law(cmp)
    return best, targets(cmp, "agent", best)


def table() -> str:
    """The README's Markdown table."""
    lines = [
        "| env id | agent success | return, agent - PD (s.e.) | return, agent - steering (s.e.) | targets met vs the best law |",
        "|---|---|---|---|---|",
    ]
    for folder in FOLDERS:
        metrics = json.loads((folder / "metrics.json").read_text())
        success = metrics["agent"]["per_seed"]["success"]
        best, met = best_law_targets(folder)
        lines.append(
            f"| `{metrics['env_id']}` | {100 * sum(success) / len(success):.0f} % | {_cell(metrics['verdict']['return'])} "
            f"| {_cell(metrics['verdict_agent_vs_steering']['return'])} | {sum(t['met'] for t in met.values())} of 4 ({NAMES[best]}) |"
        )
    return "\n".join(lines)


def _mark(target: dict, text: str) -> str:
    return f"{text} met" if target["met"] else f"**{text} missed**"


def targets_table() -> str:
    """``docs/results/policies.md``'s table: every committed folder's four targets against its run's best law."""
    lines = [
        "| folder | best law (mean return) | return, agent - best (s.e.) | steady-state error [deg] | effort / best's | chatter | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for folder in ALL_FOLDERS:
        metrics = json.loads((folder / "metrics.json").read_text())
        best, t = best_law_targets(folder)
        mean_return = sum(metrics[best]["per_seed"]["return"]) / len(metrics[best]["per_seed"]["return"])
        ret, ss, effort, chatter = t["return"], t["steady_state_rms_error_deg"], t["effort_ratio"], t["chatter"]
        cells = [
            f"`{folder.name}`",
            f"{NAMES[best]} ({mean_return:.2f})",
            _mark(ret, f"{ret['value']:+.2f} ({ret['standard_error']:.2f})"),
            _mark(ss, f"{ss['value']:.2g}"),
            _mark(effort, f"{effort['value']:.2f}x"),
            _mark(chatter, f"{100 * chatter['value']:.2g} %"),
            f"{sum(v['met'] for v in t.values())} of 4",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(), "", targets_table(), sep="\n")
