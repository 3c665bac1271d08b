"""Two-sample comparisons shared by the results scripts.

Used by plot_paired.py, certify_table.py and arms_table.py: a percentile
bootstrap of the difference of means, Welch's t-test (unequal variances),
and the arms of an experiment (NAME=DIR[:FILTER]) as both tables read them.
Each caller passes its own seeded numpy Generator, so its tables are
reproducible.
"""

import os
import re
import sys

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


def arm_files(spec, filename):
    """The arm NAME=DIR[:FILTER]: its name and {seed: path of filename}.

    DIR holds one directory per job, named by its axis values (`scoe sweep`:
    `mode=scoe,seed=3`) or `<mode>-s<seed>` (scripts/paired_runs.sh, read
    as `mode=<mode>,seed=<seed>`); FILTER is a comma-separated list of
    axis=value pairs the name must contain. Jobs without the file are
    skipped; an arm with none, or a DIR that is not a directory, exits with
    an error naming the arm.
    """
    name, rest = spec.split("=", 1)
    directory, _, flt = rest.partition(":")
    wanted = [f for f in flt.split(",") if f]
    if not os.path.isdir(directory):
        sys.exit(f"arm {name}: {directory} is not a directory (give NAME=DIR[:FILTER])")
    files = {}
    for job in sorted(os.listdir(directory)):
        path = os.path.join(directory, job, filename)
        label = re.sub(r"^(\w+)-s(\d+)$", r"mode=\1,seed=\2", job)
        m = re.search(r"(?:^|,)seed=(\d+)(?:,|$)", label)
        if not os.path.isfile(path) or not m:
            continue
        if any(w not in label.split(",") for w in wanted):
            continue
        files[int(m.group(1))] = path
    if not files:
        sys.exit(f"arm {name}: no job directories with {filename} in {directory}"
                 f" matching {wanted or 'anything'}")
    return name, files
