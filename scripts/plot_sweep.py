#!/usr/bin/python3
"""Figures 7 and 8 of the paper: test success per value of one sweep axis.

Reads the job directories of a sweep's results directory (what `scoe sweep
results ID --out DIR` and `scoe sweep run` write: DIR/<label>/curve.csv,
labels like `seed=1,ga.mu=10`), groups them by the value of AXIS (the seed
is the other axis) and draws:
  left:  test success rate vs training episodes, one colour per value, every
         seed's curve faint and the mean bold (one sd band);
  right: final test success (points: seeds; line: mean; open markers: mean
         over the last 4 snapshots) against the value, log scale;
with the random baseline's mean (and sd) when --baseline is given. Prints a
markdown table per value: seeds; final success, success over the last 4
snapshots and final mean score, each per seed and their mean; and per seed
the job's wall seconds of training and of generations (summary.txt's
train_seconds and generation_seconds).

Usage: /usr/bin/python3 scripts/plot_sweep.py DIR AXIS OUT.png
           [--add VALUE=RUN_DIR ...] [--baseline PAIRED_DIR] [--title TEXT]
  --add: a run of the same job made elsewhere (e.g. the preset's own value,
         run as the paired SCoE job); its seed is read from its
         spec.textproto.
  --baseline: a directory of <mode>-s<seed> runs (scripts/paired_runs.sh);
         its random-s* curves are the baseline.
"""
import argparse
import glob
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from plot_paired import band, final, read_curve  # noqa: E402
from plot_paired import load as load_paired  # noqa: E402


def load(root, axis, adds):
    """{value: {seed: curve}} for the complete jobs under root, plus adds."""
    runs = {}
    for d in sorted(glob.glob(os.path.join(root, "*"))):
        path = os.path.join(d, "curve.csv")
        if not os.path.isfile(os.path.join(d, "summary.txt")):
            continue  # not finished
        label = dict(kv.split("=", 1) for kv in os.path.basename(d).split(","))
        if axis not in label or "seed" not in label:
            continue
        c = read_curve(path)
        if c is not None:
            c["summary"] = read_summary(d)
            runs.setdefault(float(label[axis]), {})[int(label["seed"])] = c
    for add in adds:
        value, d = add.split("=", 1)
        with open(os.path.join(d, "spec.textproto")) as f:
            seed = int(re.search(r"^seed: (\d+)", f.read(), re.M).group(1))
        c = read_curve(os.path.join(d, "curve.csv"))
        c["summary"] = read_summary(d)
        runs.setdefault(float(value), {})[seed] = c
    return runs


def read_summary(d):
    """A job directory's summary.txt as {key: text}."""
    with open(os.path.join(d, "summary.txt")) as f:
        return dict(line.split(None, 1) for line in f if line.strip())


def name(v):
    return f"{v:g}"


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("axis")
    ap.add_argument("out")
    ap.add_argument("--add", action="append", default=[])
    ap.add_argument("--baseline")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    runs = load(a.dir, a.axis, a.add)
    if not runs:
        raise SystemExit(f"no finished job with axis {a.axis} under {a.dir}")
    values = sorted(runs)
    cmap = plt.get_cmap("viridis")
    colors = {v: cmap(i / max(1, len(values) - 1)) for i, v in enumerate(values)}
    base = load_paired(a.baseline).get("random", {}) if a.baseline else {}

    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.6))
    for v in values:
        band(left, {v: runs[v]}, v, "episodes", "success_rate",
             f"{a.axis} = {name(v)}", color=colors[v])
    if base:
        band(left, {"random": base}, "random", "episodes", "success_rate",
             "random baseline", color="black")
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
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    plt.close(fig)

    print(f"| {a.axis} | seeds | final success per seed (mean) |"
          " last 4 snapshots per seed (mean) | final mean score per seed (mean) |"
          " wall s per seed, training / generations |")
    print("|---|---|---|---|---|---|")
    for v in values:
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


if __name__ == "__main__":
    main()
