"""Two-sample comparisons shared by the results scripts.

Used by plot_paired.py, certify_table.py and arms_table.py: a percentile
bootstrap of the difference of means and Welch's t-test (unequal variances).
Each caller passes its own seeded numpy Generator, so its tables are
reproducible.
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
