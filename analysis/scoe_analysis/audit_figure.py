"""The audit curves: each approximate score's agreement with exact regret
over training, per arm and set.

Reads the arms as scoe_analysis.audit_table does and draws a 2 x 3 grid:
rows Spearman's rho and the top-k overlap, columns learnability, pvl and
maxmc; one colour per arm, solid for its buffer and dashed for the fixed
sample, each line the mean over seeds at each audited episode (undefined
rhos left out) with every seed faint.

Usage: python3 -m scoe_analysis.audit_figure OUT.png NAME=DIR[:FILTER] [NAME=DIR[:FILTER] ...]
"""
import sys

import numpy as np

from scoe_analysis.audit_table import SCORES, SETS, AuditError, load
from scoe_analysis.loader import ArmError
from scoe_analysis.plots import plt, save

FIGURES = (("spearman", "Spearman ρ with regret"),
           ("top_overlap", "top-k overlap with regret"))


def series(rows, set_name, score, figure):
    """(episodes, values) of one seed, undefined values left out."""
    pts = sorted((r["episodes"], r[figure]) for r in rows
                 if r["set"] == set_name and r["score"] == score and r[figure] is not None)
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def mean_curve(seeds, set_name, score, figure):
    """The mean over seeds at each episode any seed audited."""
    by = {}
    for rows in seeds.values():
        for x, y in zip(*series(rows, set_name, score, figure)):
            by.setdefault(int(x), []).append(y)
    xs = sorted(by)
    return np.array(xs), np.array([np.mean(by[x]) for x in xs])


def draw(audits, order, out):
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), sharex=True)
    colors = plt.get_cmap("tab10")
    for col, score in enumerate(SCORES):
        for row, (figure, label) in enumerate(FIGURES):
            ax = axes[row][col]
            for i, arm in enumerate(order):
                for set_name, style in zip(SETS, ("-", "--")):
                    seeds = audits[arm]
                    xs, ys = mean_curve(seeds, set_name, score, figure)
                    if len(xs) == 0:
                        continue
                    for rows in seeds.values():
                        sx, sy = series(rows, set_name, score, figure)
                        ax.plot(sx, sy, style, color=colors(i), alpha=0.2, lw=0.7)
                    ax.plot(xs, ys, style, color=colors(i), lw=2,
                            label=f"{arm}, {set_name} ({len(seeds)} seeds)")
            ax.axhline(0, color="grey", lw=0.6)
            ax.set_title(f"{score}: {label}", fontsize=10)
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("training episodes")
    axes[0][0].legend(fontsize=7)
    save(fig, out)


def main(argv):
    if len(argv) < 3 or not all("=" in a for a in argv[2:]):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        audits, order = load(argv[2:])
    except (ArmError, AuditError, ValueError, FileNotFoundError) as e:
        sys.exit(str(e))
    draw(audits, order, argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
