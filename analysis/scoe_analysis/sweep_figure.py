"""Figures 7 and 8 of the paper: test success per value of one sweep axis.

Reads the jobs as scoe_analysis.sweep_table does and draws:
  left:  test success rate vs training episodes, one colour per value, every
         seed's curve faint and the mean bold (one sd band);
  right: final test success (points: seeds; line: mean; open markers: mean
         over the last 4 snapshots) against the value, log scale;
with the random baseline's mean (and sd) when --baseline is given.

Usage: python3 -m scoe_analysis.sweep_figure DIR AXIS OUT.png
           [--add VALUE=JOB_DIR ...] [--baseline PAIRED_DIR] [--title TEXT]
  --baseline: a results directory whose mode=random jobs are the baseline.
"""
import argparse
import sys

import numpy as np

from scoe_analysis.loader import curves_by
from scoe_analysis.loader import last_mean as final
from scoe_analysis.loader import sweep_curves
from scoe_analysis.loader import value_text as name
from scoe_analysis.plots import band, plt, save


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("axis")
    ap.add_argument("out")
    ap.add_argument("--add", action="append", default=[])
    ap.add_argument("--baseline")
    ap.add_argument("--title", default="")
    a = ap.parse_args(argv[1:])
    runs = sweep_curves(a.dir, a.axis, a.add)
    if not runs:
        sys.exit(f"no finished job with axis {a.axis} under {a.dir}")
    values = sorted(runs)
    cmap = plt.get_cmap("viridis")
    colors = {v: cmap(i / max(1, len(values) - 1)) for i, v in enumerate(values)}
    base = curves_by(a.baseline, "mode").get("random", {}) if a.baseline else {}

    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.6))
    for v in values:
        band(left, runs[v], "episodes", "success_rate", f"{a.axis} = {name(v)}", colors[v])
    if base:
        band(left, base, "episodes", "success_rate", "random baseline", "black")
    left.set_xlabel("training episodes")
    left.set_ylabel("test success rate")
    left.grid(alpha=0.3)
    left.legend(fontsize=8)

    means = []
    for v in values:
        fin = [final(c, "success_rate", 1) for c in runs[v].values()]
        last4 = [final(c, "success_rate", 4) for c in runs[v].values()]
        right.scatter([v] * len(fin), fin, color=colors[v], s=22)
        right.scatter([v], [np.mean(last4)], facecolors="none",
                      edgecolors=colors[v], s=60)
        means.append(np.mean(fin))
    right.plot(values, means, color="tab:red", lw=1.8, label="SCoE, final (mean)")
    if base:
        b = np.array([final(c, "success_rate", 1) for c in base.values()])
        right.axhline(b.mean(), color="black", ls="--",
                      label=f"random, final ({len(b)} seeds)")
        right.axhspan(b.mean() - b.std(ddof=1), b.mean() + b.std(ddof=1),
                      color="black", alpha=0.08)
    right.set_xscale("log")
    right.minorticks_off()
    right.set_xticks(values)
    right.set_xticklabels([name(v) for v in values])
    right.set_xlabel(a.axis)
    right.set_ylabel("test success at 10,000 episodes")
    right.grid(alpha=0.3)
    right.legend(fontsize=8)
    fig.suptitle(a.title or f"test success per {a.axis}")
    save(fig, a.out)
    print(a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
