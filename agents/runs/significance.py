"""Significance of the paired comparisons: McNemar's exact test for success, and the false-positive rate of the two-s.e. rule.

Success is binary per seed, and every controller flies the same seeds, so the outcomes are paired. McNemar's
test looks only at the discordant seeds: ``n_a`` where ``a`` succeeds and ``b`` fails, ``n_b`` the reverse.
Under the null hypothesis (equal success probabilities) each discordant seed is ``a``'s with probability 1/2,
so ``n_a ~ Binomial(n_a + n_b, 1/2)``; the exact two-sided p-value is that of the binomial test (scipy's
``binomtest(n_a, n_a + n_b, 0.5)``, whose "as or less likely" rule is, for p = 1/2, twice the smaller tail),
computed here in integers, without scipy. No discordant seed: p = 1. A 64 % against 66 % success on 200 seeds
is a handful of discordant seeds, and this test says whether they are more than chance.

A paired success difference takes the values -1, 0 and 1 per seed, so its mean ``d`` and the standard error ``se``
of its mean over ``n`` seeds fix the discordant counts: ``n_a + n_b = n d^2 + n (n - 1) se^2`` and
``n_a - n_b = n d`` (``discordant_counts``). A summary that kept only those two (the robustness benchmark's
``results.json`` before this test) still gives McNemar's p-value exactly.

``TWO_SE_FALSE_POSITIVE_RATE``: the two-sided probability that a paired mean difference with no real effect
lies beyond two standard errors, under the normal approximation of the mean (``agents.runs.comparison.verdict``
calls such a difference a win). Over ``n`` such tests about ``n`` times this rate come out "better" by chance.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "TWO_SE_FALSE_POSITIVE_RATE",
    "binomial_two_sided_p",
    "discordant_counts",
    "false_positive_rate",
    "mcnemar",
    "paired_difference",
]


def paired_difference(a: ArrayLike, b: ArrayLike) -> tuple[float, float]:
    """The mean of the per-seed differences ``a - b`` and its standard error (s.d. with ddof 1 over sqrt(n); 0 for one seed)."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else 0.0


def false_positive_rate(standard_errors: float) -> float:
    """P(|Z| > ``standard_errors``) for a standard normal Z: a null paired mean beyond that many standard errors."""
    return math.erfc(standard_errors / math.sqrt(2.0))


#: P(|Z| > 2): 0.0455
TWO_SE_FALSE_POSITIVE_RATE = false_positive_rate(2.0)


def binomial_two_sided_p(k: int, n: int) -> float:
    """Exact two-sided p-value of ``k`` successes in ``n`` trials of probability 1/2: ``min(1, 2 P(X <= min(k, n - k)))``."""
    if not (isinstance(k, int | np.integer) and isinstance(n, int | np.integer)) or not 0 <= k <= n:
        raise ValueError(f"binomial_two_sided_p needs integers 0 <= k <= n, got k={k!r}, n={n!r}.")
    k, n = int(k), int(n)
    tail = sum(math.comb(n, i) for i in range(min(k, n - k) + 1))  # exact, in integers
    return min(1.0, 2 * tail / 2**n)


def mcnemar(success_a: ArrayLike, success_b: ArrayLike) -> dict[str, Any]:
    """McNemar's exact test on paired per-seed success (0 or 1) of two controllers.

    Returns ``{"a_only": n_a, "b_only": n_b, "p_value": p}``: the seeds only ``a`` succeeds on, only ``b``
    succeeds on, and the exact two-sided p-value of ``n_a`` in ``n_a + n_b`` discordant pairs.
    """
    a, b = np.asarray(success_a, dtype=float), np.asarray(success_b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"mcnemar needs two 1-d arrays of paired outcomes of one length, got shapes {a.shape} and {b.shape}.")
    for name, x in (("success_a", a), ("success_b", b)):
        if not np.isin(x, (0.0, 1.0)).all():
            raise ValueError(f"mcnemar: {name} must hold 0 or 1 per seed (success or failure), got {x[~np.isin(x, (0.0, 1.0))][:3]}.")
    n_a, n_b = int(np.sum((a == 1.0) & (b == 0.0))), int(np.sum((a == 0.0) & (b == 1.0)))
    return {"a_only": n_a, "b_only": n_b, "p_value": binomial_two_sided_p(n_a, n_a + n_b)}


def discordant_counts(mean_difference: float, standard_error: float, n: int) -> tuple[int, int]:
    """``(n_a, n_b)`` of a paired success difference over ``n`` seeds from its mean and the standard error of its mean.

    Raises ValueError where the two are not those of a difference of 0/1 outcomes (the counts come out non-integer).
    """
    if n < 2:
        raise ValueError(f"discordant_counts needs n >= 2 seeds (a standard error), got n={n}.")
    total = n * mean_difference**2 + n * (n - 1) * standard_error**2
    net = n * mean_difference
    n_a, n_b = (total + net) / 2.0, (total - net) / 2.0
    counts = round(n_a), round(n_b)
    if min(counts) < 0 or abs(n_a - counts[0]) > 1e-6 * max(1.0, n) or abs(n_b - counts[1]) > 1e-6 * max(1.0, n):
        raise ValueError(
            f"discordant_counts: mean {mean_difference!r} and standard error {standard_error!r} over {n} seeds are not "
            f"those of a paired 0/1 difference (n_a = {n_a:.6g}, n_b = {n_b:.6g}); give the success verdict's own values."
        )
    return counts
