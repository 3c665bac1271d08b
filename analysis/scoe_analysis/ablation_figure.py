"""Learning curves of the learner ablation: test success vs training episodes,
one line per variant (mean over seeds) with the seeds' min-max band.

Reads the CSV that experiments/ablation/ablation.sh writes
(variant,seed,episodes,success_rate,mean_score,mean_gap,train_wall_s).
Usage: python3 -m scoe_analysis.ablation_figure out/ablation.csv docs/figures/ablation.png
"""
import sys
from collections import defaultdict

from scoe_analysis.loader import read_rows
from scoe_analysis.plots import plt, save


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    runs = defaultdict(lambda: defaultdict(dict))  # variant -> episodes -> seed
    order = []
    for row in read_rows(argv[1]):
        v = row["variant"]
        if v not in order:
            order.append(v)
        runs[v][int(row["episodes"])][row["seed"]] = 100 * float(row["success_rate"])
    fig, ax = plt.subplots(figsize=(8, 5))
    for v in order:
        xs = sorted(runs[v])
        means = [sum(runs[v][x].values()) / len(runs[v][x]) for x in xs]
        lows = [min(runs[v][x].values()) for x in xs]
        highs = [max(runs[v][x].values()) for x in xs]
        seeds = max(len(runs[v][x]) for x in xs)
        style = dict(linewidth=2.5) if v == "fast" else dict(linewidth=1.2)
        label = f"{v} ({seeds} seed{'s' if seeds > 1 else ''})"
        (line,) = ax.plot(xs, means, marker="o", label=label, **style)
        ax.fill_between(xs, lows, highs, color=line.get_color(), alpha=0.12)
    ax.axhline(90, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("training episodes (random valid scenarios)")
    ax.set_ylabel("test success rate % (1,000 held-out scenarios)")
    ax.set_title("fast learner preset and its ablation: mean, min-max over seeds")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    save(fig, argv[2], dpi=120)
    print(f"wrote {argv[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
