"""How every bench judges a speed target: a limit and a stated margin (issue 24).

The machines these benches run on are shared: the same code measures some
percent apart from run to run. A target therefore states a margin beside its
limit: a value within the limit is ``PASS``; one beyond it but within the
margin is ``NEAR`` and passes (the target is met within the measurement's
noise); one beyond the margin is ``FAIL``, a real miss, and makes the bench
exit 1. Deterministic targets (quality figures) need no margin (0).
"""

from __future__ import annotations

__all__ = ["judge"]


def judge(
    label: str, value: float, limit: float, margin: float, *, at_least: bool = False
) -> tuple[str, bool]:
    """The verdict line and whether it passes.

    Parameters
    ----------
    label
        What is measured.
    value
        The measurement.
    limit
        The target: an upper bound, or a lower bound with ``at_least``.
    margin
        The stated noise margin, as a share of ``limit`` (0.1 = 10 %).
    at_least
        ``value`` must be at least ``limit`` (a rate) instead of at most.

    Returns
    -------
    tuple of (str, bool)
        ``"[PASS] label: value (limit ..., margin ...)"`` and whether it is
        not a ``FAIL``.
    """
    if at_least:
        within, near = value >= limit, value >= limit * (1.0 - margin)
        bound = ">="
    else:
        within, near = value <= limit, value <= limit * (1.0 + margin)
        bound = "<="
    verdict = "PASS" if within else "NEAR" if near else "FAIL"
    line = f"[{verdict}] {label}: {value:,.3g} (target {bound} {limit:,g}, margin {margin:.0%})"
    return line, verdict != "FAIL"
