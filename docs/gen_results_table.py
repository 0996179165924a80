"""The README's headline table, from the committed run folders' ``metrics.json``: one row per default-job policy.

A row: the env id, the agent's held-out success rate, and its paired return difference (standard error) against MRP PD
and against MRP steering on the same 20 held-out seeds, with the run's verdict (better beyond two standard errors, or a
tie). ``tests/test_docs.py`` checks that the README holds exactly this table. Run ``python docs/gen_results_table.py``
to print it.
"""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the default job's folders (``python train.py --env <id>``); the robust and latency folders are on the results pages
FOLDERS = sorted((ROOT / "pretrained").glob("residual_ppo_*"))
_WORDS = {"agent": "agent better", "tie": "tie", "pd": "PD better", "steering": "steering better"}


def _cell(verdict: dict) -> str:
    return f"{verdict['mean_difference']:+.2f} ({verdict['standard_error']:.2f}), {_WORDS[verdict['better']]}"


def table() -> str:
    """The Markdown table."""
    lines = [
        "| env id | agent success | return, agent - PD (s.e.) | return, agent - steering (s.e.) |",
        "|---|---|---|---|",
    ]
    for folder in FOLDERS:
        metrics = json.loads((folder / "metrics.json").read_text())
        success = metrics["agent"]["per_seed"]["success"]
        lines.append(
            f"| `{metrics['env_id']}` | {100 * sum(success) / len(success):.0f} % | {_cell(metrics['verdict']['return'])} "
            f"| {_cell(metrics['verdict_agent_vs_steering']['return'])} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    print(table())
