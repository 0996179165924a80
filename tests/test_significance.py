"""McNemar's exact test for paired success and the two-s.e. false-positive rate, against scipy on constructed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from attitude_gym.agents.runs.significance import TWO_SE_FALSE_POSITIVE_RATE, binomial_two_sided_p, mcnemar, paired_difference


def _paired(both: int, a_only: int, b_only: int, neither: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-seed success of two controllers with the given counts of each outcome pair, shuffled."""
    a = np.r_[np.ones(both), np.ones(a_only), np.zeros(b_only), np.zeros(neither)]
    b = np.r_[np.ones(both), np.zeros(a_only), np.ones(b_only), np.zeros(neither)]
    order = np.random.default_rng(both + 7 * a_only + 31 * b_only).permutation(a.size)
    return a[order], b[order]


@pytest.mark.parametrize(
    ("a_only", "b_only", "p"),
    [
        (0, 0, 1.0),  # no discordant seed: no evidence
        (3, 3, 1.0),
        (0, 5, 2 / 2**5),  # all five discordant seeds one way: 0.0625, not significant at 5 %
        (0, 6, 2 / 2**6),  # 0.03125
        (1, 9, 2 * (1 + 10) / 2**10),  # 0.021484375
        (10, 14, 2 * sum(math.comb(24, i) for i in range(11)) / 2**24),  # a 64 % vs 66 % kind of gap: p = 0.54
    ],
)
def test_mcnemar_exact_p_values_of_constructed_cases(a_only: int, b_only: int, p: float) -> None:
    a, b = _paired(120, a_only, b_only, 200 - 120 - a_only - b_only)
    out = mcnemar(a, b)
    assert (out["a_only"], out["b_only"]) == (a_only, b_only)
    assert out["p_value"] == pytest.approx(p, rel=1e-12)
    assert mcnemar(b, a)["p_value"] == out["p_value"]  # two-sided: symmetric in the pair


def test_binomial_two_sided_p_is_scipys_binomtest() -> None:
    from scipy.stats import binomtest

    cases = [(k, n) for n in range(0, 41) for k in range(n + 1)] + [(80, 200), (93, 200), (100, 200), (470, 1000), (0, 1000)]
    for k, n in cases:
        expected = 1.0 if n == 0 else binomtest(k, n, 0.5).pvalue
        assert binomial_two_sided_p(k, n) == pytest.approx(expected, rel=1e-9, abs=1e-300), (k, n)


def test_mcnemar_refuses_unpaired_or_non_binary_outcomes() -> None:
    with pytest.raises(ValueError, match="one length"):
        mcnemar(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match="success_b must hold 0 or 1"):
        mcnemar(np.ones(3), np.array([1.0, 0.5, 0.0]))
    with pytest.raises(ValueError, match="0 <= k <= n"):
        binomial_two_sided_p(5, 4)


def test_two_se_rate_is_the_normal_two_sided_tail() -> None:
    from scipy.stats import norm

    rate = TWO_SE_FALSE_POSITIVE_RATE
    assert rate == pytest.approx(2 * norm.sf(2.0), rel=1e-12)
    assert 0.045 < rate < 0.046


def test_verdict_carries_mcnemar_for_success_and_the_report_line_says_it() -> None:
    from attitude_gym.agents.evaluation import METRICS
    from attitude_gym.agents.runs.comparison import Comparison, verdict, verdict_lines

    a, b = _paired(150, 2, 12, 36)  # the agent fails 10 more seeds than PD: beyond two standard errors, p = 0.013
    base = {k: np.ones(a.size) for k in METRICS}
    cmp = Comparison("x", {}, tuple(range(a.size)), 1.0, metrics={"agent": {**base, "success": a}, "pd": {**base, "success": b}})
    v = verdict(cmp)["success"]
    assert v["mcnemar"] == {"a_only": 2, "b_only": 12, "p_value": pytest.approx(2 * sum(math.comb(14, i) for i in range(3)) / 2**14)}
    assert v["mean_difference"] == pytest.approx(-0.05) and v["better"] == "pd"  # the two-s.e. verdict is unchanged
    assert "return" in verdict(cmp) and "mcnemar" not in verdict(cmp)["return"]
    (line,) = [line for line in verdict_lines(cmp) if line.startswith("- success rate")]
    assert "McNemar's exact test: 2 seeds agent only, 12 PD only, p = 0.01294" in line


def test_paired_difference_is_the_mean_and_standard_error_of_the_per_seed_differences():
    a, b = np.array([3.0, 5.0, 4.0, 8.0]), np.array([1.0, 2.0, 4.0, 5.0])  # differences 2, 3, 0, 3
    mean, se = paired_difference(a, b)
    assert mean == pytest.approx(2.0, rel=1e-15)
    assert se == pytest.approx(math.sqrt(2.0 / 4.0), rel=1e-15)  # sample variance of (2, 3, 0, 3) is 2
    assert paired_difference([1.0], [0.25]) == (0.75, 0.0)  # one seed: no error estimate
    assert paired_difference(b, a) == (-mean, se)
