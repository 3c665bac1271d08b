"""Per-job figures of one or more arms, from each job's summary.txt.

Prints a markdown table, one row per job (arm by arm, seeds in order):
final test success, mean score and optimality gap, and the seconds of
training, generations and test snapshots.

With --cost, one row per arm instead: what the curriculum's own work
costs against its training, both timed in the same job: the seconds of
scoring levels (reevaluate_seconds: re-evaluating the population, PLR's and
ACCEL's scores, SFL's sampling) plus generations, divided by the seconds of
training, as mean ± sd over seeds with the per-seed values. Both are timed
in one process under the same load, so the ratio means more than either
time alone on a shared machine; test snapshots, certify and the audit are
observation and not counted.

Usage: python3 -m scoe_analysis.summary_table [--cost] NAME=DIR[:FILTER] ...
"""
import os
import sys

import numpy as np

from scoe_analysis.loader import ArmError, arm_files, read_summary
from scoe_analysis.stats import sd


def print_cost(specs):
    print("| arm | seeds | training s, median | scoring and generations s, median |"
          " curriculum's work / training (mean ± sd) | per seed |")
    print("|---|---|---|---|---|---|")
    for spec in specs:
        try:
            name, files = arm_files(spec, "summary.txt")
        except (ArmError, ValueError) as e:
            sys.exit(str(e))
        train, work = [], []
        for seed in sorted(files):
            s = read_summary(os.path.dirname(files[seed]))
            train.append(float(s["train_seconds"]))
            work.append(float(s.get("reevaluate_seconds", 0)) + float(s["generation_seconds"]))
        ratios = [w / t for w, t in zip(work, train)]
        spread = f" ± {sd(ratios):.3f}" if len(ratios) > 1 else ""
        print(f"| {name} | {len(ratios)} | {np.median(train):.0f} | {np.median(work):.0f} |"
              f" {np.mean(ratios):.3f}{spread} | {' / '.join(f'{r:.3f}' for r in ratios)} |")
    return 0


def main(argv):
    if len(argv) >= 2 and argv[1] == "--cost":
        if len(argv) < 3:
            print(__doc__, file=sys.stderr)
            return 2
        return print_cost(argv[2:])
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    print("| job | final success | final mean score | final gap | training s |"
          " generations s | snapshots s |")
    print("|---|---|---|---|---|---|---|")
    for spec in argv[1:]:
        try:
            name, files = arm_files(spec, "summary.txt")
        except (ArmError, ValueError) as e:
            sys.exit(str(e))
        for seed in sorted(files):
            s = read_summary(os.path.dirname(files[seed]))
            print(f"| {name}, seed {seed} | {100 * float(s['final_success_rate']):.1f}% | "
                  f"{float(s['final_mean_score']):.1f} | {float(s['final_mean_gap']):.1f} | "
                  f"{float(s['train_seconds']):.0f} | {float(s['generation_seconds']):.0f} | "
                  f"{float(s['snapshot_seconds']):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
