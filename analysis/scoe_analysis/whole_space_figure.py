"""Success over the whole scenario space against training episodes, per arm.

For each arm NAME=DIR[:FILTER] (loader.arm_files), every job's curve.csv
whole-space columns (a job certified during training, eval.certify_every:
one point per certified snapshot) and its certify.json (the final agent,
certified after the job, at its model_episodes). One colour per arm: the
mean over seeds at each episode every seed of the arm has, with one sd band,
each seed faint; an arm certified only at its end is one point with an sd
error bar. Prints the points it draws as a table (mean ± sd, seeds) so that
a README can quote them; OUT `-` prints the table only.

Usage: python3 -m scoe_analysis.whole_space_figure OUT.png|- NAME=DIR[:FILTER] [NAME=DIR[:FILTER] ...]
"""
import json
import math
import os
import sys

import numpy as np

from scoe_analysis.loader import ArmError, arm_files, read_rows
from scoe_analysis.plots import plt, save
from scoe_analysis.stats import sd


def seed_points(job_dir):
    """{episodes: whole-space success %} of one job: its certified snapshots
    and, when it has a certify.json, its final agent."""
    points = {}
    for r in read_rows(os.path.join(job_dir, "curve.csv")):
        rate = r.get("whole_space_success_rate")
        if rate is None or rate in ("", "nan"):
            continue
        points[int(float(r["episodes"]))] = 100.0 * float(rate)
    cert = os.path.join(job_dir, "certify.json")
    if os.path.isfile(cert):
        with open(cert) as f:
            report = json.load(f)
        points[int(report["model_episodes"])] = 100.0 * float(report["success_rate"])
    return points


def load(specs):
    """{arm: {seed: {episodes: %}}} and the arms in order."""
    arms, order = {}, []
    for spec in specs:
        name, files = arm_files(spec, "curve.csv")
        order.append(name)
        seeds = {seed: seed_points(os.path.dirname(path))
                 for seed, path in files.items()}
        seeds = {s: p for s, p in seeds.items() if p}
        if not seeds:
            raise ArmError(f"arm {name}: no job has a whole-space success "
                           "(certify.json or curve.csv's certify columns)")
        arms[name] = seeds
    return arms, order


def mean_points(seeds):
    """[(episodes, mean, sd, n)] at each episode every seed has."""
    common = set.intersection(*(set(p) for p in seeds.values()))
    out = []
    for e in sorted(common):
        values = [p[e] for p in seeds.values()]
        out.append((e, float(np.mean(values)), sd(values), len(values)))
    return out


def draw(arms, order, out):
    """The figure, without the untrained agents of episode 0 (0%, which
    would squash every curve against the top)."""
    arms = {a: {s: {e: v for e, v in p.items() if e > 0} for s, p in seeds.items()}
            for a, seeds in arms.items()}
    fig, ax = plt.subplots(figsize=(8, 5))
    colors = plt.get_cmap("tab10")
    for i, arm in enumerate(order):
        seeds = arms[arm]
        for p in seeds.values():
            xs = sorted(p)
            ax.plot(xs, [p[x] for x in xs], "o-" if len(xs) > 1 else "o",
                    color=colors(i), alpha=0.25, lw=0.8, ms=3)
        pts = mean_points(seeds)
        if not pts:
            continue
        xs = np.array([p[0] for p in pts])
        ms = np.array([p[1] for p in pts])
        ss = np.array([0.0 if math.isnan(p[2]) else p[2] for p in pts])
        label = f"{arm} ({len(seeds)} seeds)"
        if len(xs) > 1:
            ax.plot(xs, ms, "o-", color=colors(i), lw=2.2, ms=4, label=label)
            ax.fill_between(xs, ms - ss, ms + ss, color=colors(i), alpha=0.12)
        else:
            ax.errorbar(xs, ms, yerr=ss, fmt="s", color=colors(i), ms=7,
                        capsize=4, label=label)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("success over all 229,765 scenarios, %")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    save(fig, out)


def print_table(arms, order):
    print("| arm | episodes | seeds | whole-space success, % (mean ± sd) |")
    print("|---|---|---|---|")
    for arm in order:
        for e, m, s, n in mean_points(arms[arm]):
            spread = "" if math.isnan(s) else f" ± {s:.2f}"
            print(f"| {arm} | {e:,} | {n} | {m:.2f}{spread} |")


def main(argv):
    if len(argv) < 3 or not all("=" in a for a in argv[2:]):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        arms, order = load(argv[2:])
    except (ArmError, ValueError, KeyError, FileNotFoundError) as e:
        sys.exit(str(e))
    if argv[1] != "-":
        draw(arms, order, argv[1])
    print_table(arms, order)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
