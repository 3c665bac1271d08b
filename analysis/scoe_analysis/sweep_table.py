"""The table of Figs. 7 and 8: test success per value of one sweep axis.

Reads the finished jobs of a sweep's results directory (DIR/<label>/ with
curve.csv and summary.txt, labels like `ga.mu=10,seed=1`), groups them by
the value of AXIS (the seed is the other axis) and prints a markdown table
per value: seeds; final success, success over the last 4 snapshots and
final mean score, each per seed and their mean; and per seed the job's
wall seconds of training and of generations (summary.txt's train_seconds
and generation_seconds).

Usage: python3 -m scoe_analysis.sweep_table DIR AXIS [--add VALUE=JOB_DIR ...]
  --add: a job of the same sweep run elsewhere (e.g. the preset's own
         value, run as the paired SCoE job), its seed from its folder name.
"""
import argparse
import sys

import numpy as np

from scoe_analysis.loader import last_mean as final
from scoe_analysis.loader import sweep_curves
from scoe_analysis.loader import value_text as name


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("axis")
    ap.add_argument("--add", action="append", default=[])
    a = ap.parse_args(argv[1:])
    runs = sweep_curves(a.dir, a.axis, a.add)
    if not runs:
        sys.exit(f"no finished job with axis {a.axis} under {a.dir}")
    print(f"| {a.axis} | seeds | final success per seed (mean) |"
          " last 4 snapshots per seed (mean) | final mean score per seed (mean) |"
          " wall s per seed, training / generations |")
    print("|---|---|---|---|---|---|")
    for v in sorted(runs):
        seeds = sorted(runs[v])
        fin = [100 * final(runs[v][s], "success_rate", 1) for s in seeds]
        last4 = [100 * final(runs[v][s], "success_rate", 4) for s in seeds]
        score = [final(runs[v][s], "mean_score", 1) for s in seeds]
        wall = [f"{float(runs[v][s]['summary']['train_seconds']):.0f} / "
                f"{float(runs[v][s]['summary']['generation_seconds']):.0f}"
                for s in seeds]
        print(f"| {name(v)} | {','.join(map(str, seeds))} | "
              f"{' / '.join(f'{x:.1f}%' for x in fin)} ({np.mean(fin):.1f}%) | "
              f"{' / '.join(f'{x:.1f}%' for x in last4)} ({np.mean(last4):.1f}%) | "
              f"{' / '.join(f'{x:.1f}' for x in score)} ({np.mean(score):.1f}) | "
              f"{'; '.join(wall)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
