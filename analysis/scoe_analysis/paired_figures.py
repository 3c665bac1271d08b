"""Figures 4-6 of the paper from SCoE/random runs over seeds.

Reads the jobs of DIR (folders mode=<mode>,seed=<seed> with curve.csv:
episodes,train_seconds,mean_score,success_rate,mean_gap,...) and draws, per
figure, every seed's curve faint and the mean over seeds bold with a band
of one standard deviation:
  PREFIXfig4.png  test score vs training episodes   (beside it: optimality gap)
  PREFIXfig5.png  test score vs training wall time  (the curve's train_seconds)
  PREFIXfig6.png  test success rate vs training episodes
Their table is scoe_analysis.paired_table.

Usage: python3 -m scoe_analysis.paired_figures DIR [OUT_PREFIX]
  OUT_PREFIX defaults to DIR/ (e.g. docs/figures/standard- gives
  docs/figures/standard-fig4.png ...).
"""
import os
import sys

import numpy as np

from scoe_analysis.loader import curves_by
from scoe_analysis.plots import MODE_COLORS, band, plt, save


def figure(runs, path, panels, title):
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.2))
    axes = np.atleast_1d(axes)
    for ax, (x, y, xl, yl) in zip(axes, panels):
        for mode in ("scoe", "random"):
            band(ax, runs.get(mode, {}), x, y, mode, MODE_COLORS[mode])
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    save(fig, path)


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = argv[1]
    prefix = argv[2] if len(argv) > 2 else os.path.join(root, "")
    runs = curves_by(root, "mode")
    if not runs:
        sys.exit(f"no mode=<mode>,seed=<seed>/curve.csv under {root}")
    figure(runs, prefix + "fig4.png",
           [("episodes", "mean_score", "training episodes", "mean test score"),
            ("episodes", "mean_gap", "training episodes", "mean optimality gap")],
           "Fig. 4: test score per training episode")
    figure(runs, prefix + "fig5.png",
           [("train_seconds", "mean_score", "training wall time (s)", "mean test score")],
           "Fig. 5: test score per second of training")
    figure(runs, prefix + "fig6.png",
           [("episodes", "success_rate", "training episodes", "test success rate")],
           "Fig. 6: test success per training episode")
    for n in (4, 5, 6):
        print(f"{prefix}fig{n}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
