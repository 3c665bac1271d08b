#!/usr/bin/python3
"""Plots the paper's figures 4-6 from a `scoe compare` results directory.

    scripts/plot.py DIR [--out DIR/plots]

Reads DIR/<mode>-seed<S>/curve.csv for mode in scoe, random and writes
fig4_score_vs_episodes.png, fig5_score_vs_time.png and
fig6_success_vs_episodes.png: the mean over seeds with the min-max band.
Needs Debian's python3-matplotlib (run with /usr/bin/python3).
"""
import argparse
import csv
import glob
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot.py needs matplotlib: apt-get install python3-matplotlib, "
             "then run with /usr/bin/python3")


def read_curves(root, mode):
    runs = []
    for path in sorted(glob.glob(os.path.join(root, f"{mode}-seed*", "curve.csv"))):
        with open(path) as f:
            rows = list(csv.DictReader(f))
        runs.append({k: [float(r[k]) for r in rows] for k in rows[0]})
    return runs


def band(ax, runs, x, y, label, scale=1.0):
    if not runs:
        return
    n = min(len(r[y]) for r in runs)
    xs = [sum(r[x][i] for r in runs) / len(runs) for i in range(n)]
    ys = [[r[y][i] * scale for r in runs] for i in range(n)]
    mean = [sum(v) / len(v) for v in ys]
    ax.plot(xs, mean, label=f"{label} (n={len(runs)})")
    ax.fill_between(xs, [min(v) for v in ys], [max(v) for v in ys], alpha=0.2)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("dir")
    p.add_argument("--out")
    a = p.parse_args()
    out = a.out or os.path.join(a.dir, "plots")
    os.makedirs(out, exist_ok=True)
    curves = {m: read_curves(a.dir, m) for m in ("scoe", "random")}
    if not any(curves.values()):
        sys.exit(f"no */curve.csv under {a.dir}")
    figs = [
        ("fig4_score_vs_episodes.png", "episodes", "mean_score", "training episodes", "mean test score", 1),
        ("fig5_score_vs_time.png", "train_seconds", "mean_score", "training wall-clock time (s)", "mean test score", 1),
        ("fig6_success_vs_episodes.png", "episodes", "success_rate", "training episodes", "test success rate (%)", 100),
    ]
    for name, x, y, xl, yl, scale in figs:
        fig, ax = plt.subplots(figsize=(6, 4))
        for mode, runs in curves.items():
            band(ax, runs, x, y, "SCoE" if mode == "scoe" else "random", scale)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(out, name), dpi=120)
        plt.close(fig)
        print(os.path.join(out, name))


if __name__ == "__main__":
    main()
