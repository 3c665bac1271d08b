"""Markdown table from the CSV rows of experiments/ablation/ablation.sh: per variant, the
mean (and per-seed) test success at each checkpoint with the mean training
wall time to it, and the mean optimality gap at the last checkpoint.

Usage: python3 -m scoe_analysis.ablation_table out/ablation.csv
"""
import sys
from collections import defaultdict

from scoe_analysis.loader import read_rows


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    rows = defaultdict(lambda: defaultdict(dict))
    order, checkpoints = [], set()
    for r in read_rows(argv[1]):
        v = r["variant"]
        if v not in order:
            order.append(v)
        e = int(r["episodes"])
        checkpoints.add(e)
        rows[v][e][r["seed"]] = r
    cps = sorted(checkpoints)
    print("| variant | seeds | " + " | ".join(
        f"success at {e:,}" for e in cps) + " | mean gap at the last |")
    print("|---" * (len(cps) + 3) + "|")
    for v in order:
        cells = []
        for e in cps:
            runs = rows[v].get(e, {})
            if not runs:
                cells.append("–")
                continue
            vals = [100 * float(runs[s]["success_rate"]) for s in sorted(runs)]
            mean = sum(vals) / len(vals)
            each = " / ".join(f"{x:.1f}" for x in vals)
            walls = [float(runs[s]["train_wall_s"]) for s in runs
                     if runs[s].get("train_wall_s")]
            wall = (f", {sum(walls) / len(walls) / 60:.1f} min" if walls
                    else "")
            cells.append(f"**{mean:.1f}%**" + (f" ({each})" if len(vals) > 1
                                               else "") + wall)
        last = max(rows[v])
        runs = rows[v][last]
        gap = sum(float(r["mean_gap"]) for r in runs.values()) / len(runs)
        seeds = ",".join(sorted({s for e in rows[v] for s in rows[v][e]}))
        print(f"| {v} | {seeds} | " + " | ".join(cells) +
              f" | {gap:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
