"""Markdown tables of `scoe certify --json` reports over seeds.

Reads DIR/mode=<mode>,seed=<seed>/certify.json (what `scoe certify --model
JOB/model.pb [--hardest JOB/hardest.csv] --json` writes) and prints:
  1. one row per agent: success over the whole space, failed scenarios,
     score CVaR 1% and 5%, gap CVaR 1%, and (SCoE) how many of the GA's
     hardest scenarios are in the agent's true worst 1%;
  2. per mode, mean +- sd over seeds, and SCoE - random with Welch's t-test
     (scoe_analysis.stats) and a bootstrap 95% interval (10,000 resamples, seed 0).
When every report has the sealed split's halves (`split`, every report
since issue 33), both tables gain each half's success and failed
scenarios and the generalisation gap (training-half minus sealed-half
success, in points).

Usage: python3 -m scoe_analysis.certify_table DIR
       python3 -m scoe_analysis.certify_table NAME=DIR[:FILTER] [NAME=DIR[:FILTER] ...]
The second form reads arms as scoe_analysis.arms_table does (FILTER a
comma-separated list of axis=value pairs the name must contain, the seed
from `seed=N`), one certify.json per job, and compares every arm with the
first.
"""
import json
import os
import sys

import numpy as np

from scoe_analysis.loader import ArmError, arm_files, job_dirs
from scoe_analysis.stats import bootstrap_ci, sd, test_cell

FIGURES = [
    ("success over the whole space, %", lambda r: 100 * r["success_rate"]),
    ("failed scenarios", lambda r: r["failed"]),
    ("score CVaR 1%", lambda r: r["score"]["cvar1"]),
    ("score CVaR 5%", lambda r: r["score"]["cvar5"]),
    ("gap CVaR 1%", lambda r: r["gap"]["cvar1"]),
]

# The halves of the sealed split (common/domain/split.h).
SPLIT_FIGURES = [
    ("sealed-half success, %", lambda r: 100 * half(r, "sealed", "success_rate")),
    ("sealed-half failed", lambda r: half(r, "sealed", "failed")),
    ("training-half success, %", lambda r: 100 * half(r, "training", "success_rate")),
    ("training-half failed", lambda r: half(r, "training", "failed")),
    ("generalisation gap, points", lambda r: 100 * (
        half(r, "training", "success_rate") - half(r, "sealed", "success_rate"))),
]


def half(report, name, field):
    """A figure of one half of the split (0 where the JSON omits it)."""
    return report["split"][name].get(field, 0)


def has_split(reports):
    return bool(reports) and all("split" in r for r in reports.values())


def load(root):
    """{(mode, seed): report} of the jobs under root with a certify.json."""
    reports = {}
    for labels, job in job_dirs(root):
        path = os.path.join(job, "certify.json")
        if "mode" in labels and "seed" in labels and os.path.isfile(path):
            with open(path) as f:
                reports[(labels["mode"], int(labels["seed"]))] = json.load(f)
    return reports


def load_arms(specs):
    """{(arm, seed): report} and the arms in order, from NAME=DIR[:FILTER]."""
    reports, order = {}, []
    for spec in specs:
        name, files = arm_files(spec, "certify.json")
        order.append(name)
        for seed, path in files.items():
            with open(path) as f:
                reports[(name, seed)] = json.load(f)
    return reports, order


def compare(reports, first, second, rng, label, figures=FIGURES):
    """The mean +- sd table of arm `first` against arm `second`."""
    a_reports = [r for (mm, _), r in sorted(reports.items()) if mm == first]
    b_reports = [r for (mm, _), r in sorted(reports.items()) if mm == second]
    n = (len(a_reports), len(b_reports))
    print(f"| figure ({label[0]} {n[0]} seeds, {label[1]} {n[1]}) | {label[0]} (mean ± sd) |"
          f" {label[1]} (mean ± sd) | {label[0]} − {label[1]}, bootstrap 95% CI | Welch t, p |")
    print("|---|---|---|---|---|")
    for name, get in figures:
        a = np.array([get(r) for r in a_reports], dtype=float)
        b = np.array([get(r) for r in b_reports], dtype=float)
        cell = lambda x: f"{x.mean():,.1f} ± {sd(x):,.1f}"
        if len(a) > 1 and len(b) > 1:
            test = test_cell(a, b)
            lo, hi = bootstrap_ci(a, b, rng)
            ci = f"{a.mean() - b.mean():+,.1f} [{lo:+,.1f}, {hi:+,.1f}]"
        else:
            test, ci = "–", f"{a.mean() - b.mean():+,.1f}"
        print(f"| {name} | {cell(a)} | {cell(b)} | {ci} | {test} |")


def main(argv):
    arms = len(argv) >= 2 and all("=" in a for a in argv[1:])
    if len(argv) != 2 and not arms:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        if arms:
            reports, order = load_arms(argv[1:])
        else:
            reports = load(argv[1])
    except (ArmError, ValueError, FileNotFoundError) as e:
        sys.exit(str(e))
    if not arms and not reports:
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
    figures = FIGURES
    if has_split(reports):
        figures = FIGURES + SPLIT_FIGURES
        print("| agent | sealed-half success | sealed-half failed |"
              " training-half success | training-half failed | gap, points |")
        print("|---|---|---|---|---|---|")
        for (mode, seed), r in sorted(reports.items()):
            s, t = (100 * half(r, h, "success_rate") for h in ("sealed", "training"))
            print(f"| {mode}, seed {seed} | {s:.2f}% | {half(r, 'sealed', 'failed'):,} |"
                  f" {t:.2f}% | {half(r, 'training', 'failed'):,} | {t - s:+.2f} |")
        print()
    rng = np.random.default_rng(0)
    if arms:
        for other in order[1:]:
            compare(reports, other, order[0], rng, (other, order[0]), figures)
            print()
        return 0
    if not any(m == "scoe" for m, _ in reports) or not any(
            m == "random" for m, _ in reports):
        return 0
    compare(reports, "scoe", "random", rng, ("SCoE", "random"), figures)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
