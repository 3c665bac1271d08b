"""The final figures of SCoE against random over seeds, with their tests.

Reads the jobs of DIR (folders mode=<mode>,seed=<seed> with curve.csv) and
prints a markdown table of test success, mean score and optimality gap at
the last snapshot and averaged over the last 4 snapshots, SCoE and random
each as mean +- sd over seeds, with Welch's t-test and a bootstrap 95%
interval of the difference SCoE - random (10,000 resamples, seed 20191).

Usage: python3 -m scoe_analysis.paired_table DIR
"""
import sys

import numpy as np

from scoe_analysis.loader import curves_by
from scoe_analysis.loader import last_mean as final
from scoe_analysis.stats import bootstrap_ci, test_cell


def stats_table(runs):
    lines = ["| figure | SCoE (mean ± sd) | random (mean ± sd) | SCoE − random, "
             "bootstrap 95% CI | Welch t, p |", "|---|---|---|---|---|"]
    rng = np.random.default_rng(20191)
    for key, name, scale in (("success_rate", "success %", 100),
                             ("mean_score", "mean score", 1),
                             ("mean_gap", "optimality gap", 1)):
        for last, when in ((1, "final"), (4, "last 4 snapshots")):
            a = np.array([final(c, key, last) for c in runs.get("scoe", {}).values()]) * scale
            b = np.array([final(c, key, last) for c in runs.get("random", {}).values()]) * scale
            if len(a) == 0 or len(b) == 0:
                continue
            lo, hi = bootstrap_ci(a, b, rng)
            tp = test_cell(a, b) if len(a) > 1 and len(b) > 1 else "–"
            sd = lambda v: f" ± {v.std(ddof=1):.1f}" if len(v) > 1 else ""
            lines.append(f"| {name}, {when} | {a.mean():.1f}{sd(a)} (n={len(a)}) | "
                         f"{b.mean():.1f}{sd(b)} (n={len(b)}) | "
                         f"{a.mean() - b.mean():+.1f} [{lo:+.1f}, {hi:+.1f}] | {tp} |")
    return "\n".join(lines)


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    runs = curves_by(argv[1], "mode")
    if not runs:
        sys.exit(f"no mode=<mode>,seed=<seed>/curve.csv under {argv[1]}")
    print(stats_table(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
