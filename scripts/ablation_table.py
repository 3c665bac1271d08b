#!/usr/bin/python3
"""Markdown tables from the CSV rows of scripts/ablation.sh: per variant, the
mean (and per-seed) test success at each checkpoint, and the mean training
wall time to the last checkpoint.

Usage: /usr/bin/python3 scripts/ablation_table.py out/ablation.csv
"""
import csv
import sys
from collections import defaultdict


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    rows = defaultdict(lambda: defaultdict(dict))
    order, checkpoints = [], set()
    with open(argv[1]) as f:
        for r in csv.DictReader(f):
            v = r["variant"]
            if v not in order:
                order.append(v)
            e = int(r["episodes"])
            checkpoints.add(e)
            rows[v][e][r["seed"]] = r
    cps = sorted(checkpoints)
    print("| variant | seeds | " + " | ".join(
        f"success at {e:,}" for e in cps) + " | gap at last | wall to last |")
    print("|---" * (len(cps) + 4) + "|")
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
            cells.append(f"**{mean:.1f}%**" + (f" ({each})" if len(vals) > 1
                                               else ""))
        last = max(rows[v])
        runs = rows[v][last]
        gap = sum(float(r["mean_gap"]) for r in runs.values()) / len(runs)
        wall = [float(r["train_wall_s"]) for r in runs.values()
                if r["train_wall_s"]]
        wall_s = f"{sum(wall) / len(wall) / 60:.1f} min" if wall else "–"
        seeds = ",".join(sorted({s for e in rows[v] for s in rows[v][e]}))
        print(f"| {v} | {seeds} | " + " | ".join(cells) +
              f" | {gap:.1f} | {wall_s} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
