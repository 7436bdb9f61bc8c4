"""How many seeded cases a statistical test draws, and the coverage it must then reach.

`make test` runs the first `quick` seeds of each statistical test; ``pytest --full`` (`make
test-full`) runs all `full` of them. Either way the acceptance bound is the binomial one of the
count drawn, so a test fails an honest interval no more often than `risk`, whatever its size.
"""

from scipy import stats

FULL = False  # pytest --full (set by conftest.py before the test modules are imported)


def seeds(quick: int, full: int) -> int:
    """The number of seeded cases: `quick` in `make test`, `full` with ``pytest --full``."""
    return full if FULL else quick


def least_hits(n: int, rate: float, risk: float = 1e-3) -> int:
    """The fewest hits out of `n` an interval of coverage `rate` reaches but with `risk`.

    The largest k with P(X < k) <= `risk` for X ~ Binomial(n, rate): an interval that covers
    as often as it claims gives fewer than k hits with probability at most `risk`.
    """
    return int(stats.binom.ppf(risk, n, rate))
