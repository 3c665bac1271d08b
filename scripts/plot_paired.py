#!/usr/bin/python3
"""Figures 4-6 of the paper from SCoE/random runs over seeds, and their stats.

Reads results directories named <mode>-s<seed> (what scripts/paired_runs.sh
and `scoe results` write: curve.csv with
episodes,train_seconds,mean_score,success_rate,mean_gap,model_version) under
DIR and draws, per figure, every seed's curve faint and the mean over seeds
bold with a band of one standard deviation:
  fig4.png  test score vs training episodes   (beside it: optimality gap)
  fig5.png  test score vs training wall time  (the curve's train_seconds)
  fig6.png  test success rate vs training episodes
and prints a markdown table of the final figures (at the last snapshot and
averaged over the last 4 snapshots), mean +- sd over seeds, with Welch's
t-test (scipy) and a bootstrap 95% interval of the difference SCoE - random.

Usage: /usr/bin/python3 scripts/plot_paired.py DIR [OUT_PREFIX]
  OUT_PREFIX defaults to DIR/ (e.g. docs/figures/standard- gives
  docs/figures/standard-fig4.png ...).
"""
import csv
import glob
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from compare import bootstrap_ci, welch  # noqa: E402

COLORS = {"scoe": "tab:red", "random": "tab:blue"}


def read_curve(path):
    """A curve.csv as {column: numpy array}; None when it has no rows."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def load(root):
    runs = {}
    for d in sorted(glob.glob(os.path.join(root, "*-s*"))):
        m = re.fullmatch(r"(\w+)-s(\d+)", os.path.basename(d))
        path = os.path.join(d, "curve.csv")
        if not m or not os.path.isfile(path):
            continue
        cols = read_curve(path)
        if cols is None:
            continue
        runs.setdefault(m.group(1), {})[int(m.group(2))] = cols
    return runs


def band(ax, runs, mode, x, y, label, color=None):
    curves = runs.get(mode, {})
    if not curves:
        return
    color = color or COLORS.get(mode)
    for c in curves.values():
        ax.plot(c[x], c[y], color=color, alpha=0.25, lw=0.8)
    n = min(len(c[y]) for c in curves.values())
    ys = np.stack([c[y][:n] for c in curves.values()])
    xs = np.stack([c[x][:n] for c in curves.values()]).mean(axis=0)
    mean, sd = ys.mean(axis=0), ys.std(axis=0, ddof=1) if len(ys) > 1 else 0
    ax.plot(xs, mean, color=color, lw=2.2,
            label=f"{label} ({len(curves)} seeds)")
    ax.fill_between(xs, mean - sd, mean + sd, color=color, alpha=0.12)


def figure(runs, path, panels, title):
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.2))
    axes = np.atleast_1d(axes)
    for ax, (x, y, xl, yl) in zip(axes, panels):
        for mode in ("scoe", "random"):
            band(ax, runs, mode, x, y, mode)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def final(c, key, last):
    return float(c[key][-last:].mean())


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
            if len(a) > 1 and len(b) > 1:
                t, p = welch(a, b)
                tp = f"{t:.2f}, {p:.3f}"
            else:
                tp = "–"
            sd = lambda v: f" ± {v.std(ddof=1):.1f}" if len(v) > 1 else ""
            lines.append(f"| {name}, {when} | {a.mean():.1f}{sd(a)} (n={len(a)}) | "
                         f"{b.mean():.1f}{sd(b)} (n={len(b)}) | "
                         f"{a.mean() - b.mean():+.1f} [{lo:+.1f}, {hi:+.1f}] | {tp} |")
    return "\n".join(lines)


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    root = sys.argv[1]
    prefix = sys.argv[2] if len(sys.argv) > 2 else os.path.join(root, "")
    runs = load(root)
    if not runs:
        sys.exit(f"no <mode>-s<seed>/curve.csv under {root}")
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
    print(stats_table(runs))


if __name__ == "__main__":
    main()
