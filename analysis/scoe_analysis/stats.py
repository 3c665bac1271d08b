"""Two-sample comparisons and the number formats of every table.

A percentile bootstrap of the difference of means and Welch's t-test
(unequal variances). Each caller passes its own seeded numpy Generator, so
its tables are reproducible.
"""

import numpy as np
from scipy import stats


def bootstrap_ci(a, b, rng, n=10000):
    """95% percentile-bootstrap interval of mean(a) - mean(b).

    Each of the n resamples draws len(a) values from a and then len(b) values
    from b, with replacement.
    """
    diffs = [rng.choice(a, len(a)).mean() - rng.choice(b, len(b)).mean()
             for _ in range(n)]
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return lo, hi


def welch(a, b):
    """Welch's t statistic and two-sided p value of a against b."""
    t, p = stats.ttest_ind(a, b, equal_var=False)
    return t, p


def sd(values):
    """The sample standard deviation (ddof 1); nan for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    return v.std(ddof=1) if len(v) > 1 else float("nan")


def format_p(p):
    """A p value to 3 decimals; below 0.0005 (which would print 0.000), `< 0.001`."""
    return "< 0.001" if p < 0.0005 else f"{p:.3f}"


def test_cell(a, b):
    """`t, p` of Welch's test of a against b, as the tables print it."""
    t, p = welch(a, b)
    return f"{t:.2f}, {format_p(p)}"
