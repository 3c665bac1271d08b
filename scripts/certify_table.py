#!/usr/bin/python3
"""Markdown tables of `scoe certify --json` reports over seeds.

Reads DIR/<mode>-s<seed>/certify.json (what `scoe certify --model
<mode>-s<seed>/model.pb [--hardest <mode>-s<seed>/hardest.csv] --json`
writes) and prints:
  1. one row per agent: success over the whole space, failed scenarios,
     score CVaR 1% and 5%, gap CVaR 1%, and (SCoE) how many of the GA's
     hardest scenarios are in the agent's true worst 1%;
  2. per mode, mean +- sd over seeds, and SCoE - random with Welch's t-test
     (scipy) and a bootstrap 95% interval (10,000 resamples, seed 0).

Usage: /usr/bin/python3 scripts/certify_table.py DIR
"""
import glob
import json
import os
import re
import sys

import numpy as np

from compare import bootstrap_ci, welch

FIGURES = [
    ("success over the whole space, %", lambda r: 100 * r["success_rate"]),
    ("failed scenarios", lambda r: r["failed"]),
    ("score CVaR 1%", lambda r: r["score"]["cvar1"]),
    ("score CVaR 5%", lambda r: r["score"]["cvar5"]),
    ("gap CVaR 1%", lambda r: r["gap"]["cvar1"]),
]


def load(root):
    reports = {}
    for path in sorted(glob.glob(os.path.join(root, "*-s*", "certify.json"))):
        m = re.fullmatch(r"(\w+)-s(\d+)", os.path.basename(os.path.dirname(path)))
        if not m:
            continue
        with open(path) as f:
            reports[(m.group(1), int(m.group(2)))] = json.load(f)
    return reports


def main(argv):
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    reports = load(argv[1])
    if not reports:
        print(f"no */certify.json under {argv[1]}", file=sys.stderr)
        return 1
    print("| agent | success over the whole space | failed scenarios |"
          " score CVaR 1% | score CVaR 5% | gap CVaR 1% | GA's hardest in the worst 1% |")
    print("|---|---|---|---|---|---|---|")
    for (mode, seed), r in sorted(reports.items()):
        h = r.get("hardest")
        hard = f"{h['in_worst1']} of {h['count']}" if h else "–"
        print(f"| {mode}, seed {seed} | {100 * r['success_rate']:.2f}% | "
              f"{r['failed']:,} | {r['score']['cvar1']:,.1f} | "
              f"{r['score']['cvar5']:,.1f} | {r['gap']['cvar1']:,.1f} | {hard} |")
    print()
    modes = {m: [r for (mm, _), r in sorted(reports.items()) if mm == m]
             for m in ("scoe", "random")}
    if not modes["scoe"] or not modes["random"]:
        return 0
    rng = np.random.default_rng(0)
    n = (len(modes["scoe"]), len(modes["random"]))
    print(f"| figure (SCoE {n[0]} seeds, random {n[1]}) | SCoE (mean ± sd) |"
          " random (mean ± sd) | SCoE − random, bootstrap 95% CI | Welch t, p |")
    print("|---|---|---|---|---|")
    for name, get in FIGURES:
        a = np.array([get(r) for r in modes["scoe"]], dtype=float)
        b = np.array([get(r) for r in modes["random"]], dtype=float)
        sd = lambda x: x.std(ddof=1) if len(x) > 1 else float("nan")
        cell = lambda x: f"{x.mean():,.1f} ± {sd(x):,.1f}"
        if len(a) > 1 and len(b) > 1:
            t, p = welch(a, b)
            lo, hi = bootstrap_ci(a, b, rng)
            test = f"{t:.2f}, {p:.3f}"
            ci = f"{a.mean() - b.mean():+,.1f} [{lo:+,.1f}, {hi:+,.1f}]"
        else:
            test, ci = "–", f"{a.mean() - b.mean():+,.1f}"
        print(f"| {name} | {cell(a)} | {cell(b)} | {ci} | {test} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
