"""The audit of the approximate curriculum scores, over arms and seeds.

Reads each arm's jobs' audit.csv (eval.audit_every; docs/coevolution.md,
"The audit": one row per snapshot, set and score with Spearman's rho and the
top-k overlap against exact regret) and prints two markdown tables:
  1. per arm, set (buffer, sample) and score (learnability, pvl, maxmc):
     Spearman's rho and the top-k overlap, early and late, as mean ± sd over
     seeds of each seed's mean over its audits in the window (early: at most
     half of the seed's last audited episode; late: the rest; an undefined
     rho, an empty cell, is left out of the seed's mean);
  2. per arm, the share of the final agent's true worst 1% its buffer held:
     from certify.json's "members" (`scoe certify --members`), else from
     members.json's (the same report, saved beside certify.json), else the
     last row of worst1.csv (eval.certify_every with the audit); beside it
     what a uniformly random set of as many scenarios holds on average,
     members / N of it (N: the report's scenarios, else the default
     layout's 229,765 valid scenarios, docs/domain.md).
With --pooled, a third table answers the question across all the arms
given: per set and score, every audit after training began (episodes > 0)
of every seed of every arm pooled: how many there were, the mean Spearman's
rho, how many had rho > 0, how many of the arms had a mean rho > 0, the mean
top-k overlap and the overlap random ranking gives (k/n on average).

Usage: python3 -m scoe_analysis.audit_table [--pooled] NAME=DIR[:FILTER] [NAME=DIR[:FILTER] ...]
The arms are read as scoe_analysis.arms_table does (DIR holds one folder per
job, FILTER a comma-separated list of axis=value pairs the name must contain,
the seed from `seed=N`).
"""
import json
import os
import sys

import numpy as np

from scoe_analysis.loader import ArmError, arm_files, read_rows
from scoe_analysis.stats import sd

SETS = ("buffer", "sample")
SCORES = ("learnability", "pvl", "maxmc")
COLUMNS = ("episodes", "model_version", "set", "score", "scenarios", "k",
           "spearman", "top_overlap")


# The valid scenarios of the default layout (docs/domain.md): the N of a
# job whose whole-space certify left no report in its folder (worst1.csv only).
DEFAULT_SCENARIOS = 229765


class AuditError(ValueError):
    """An audit.csv that is not the audit's."""


def read_audit(path):
    """An audit.csv as a list of rows: {column: value}, spearman None when empty."""
    rows = read_rows(path)
    if rows and tuple(rows[0]) != COLUMNS:
        raise AuditError(f"{path}: the header is {','.join(rows[0])}, "
                         f"expected {','.join(COLUMNS)}")
    out = []
    for r in rows:
        out.append({
            "episodes": int(r["episodes"]), "set": r["set"], "score": r["score"],
            "scenarios": int(r["scenarios"]), "k": int(r["k"]),
            "spearman": float(r["spearman"]) if r["spearman"] else None,
            "top_overlap": float(r["top_overlap"]),
        })
    return out


def load(specs):
    """{arm: {seed: rows}} and the arms in order, from NAME=DIR[:FILTER]."""
    audits, order = {}, []
    for spec in specs:
        name, files = arm_files(spec, "audit.csv")
        order.append(name)
        audits[name] = {seed: read_audit(path) for seed, path in sorted(files.items())}
    return audits, order


def window(rows, which):
    """The rows of the early or late half of a seed's audits."""
    if not rows:
        return []
    half = max(r["episodes"] for r in rows) / 2
    if which == "early":
        return [r for r in rows if r["episodes"] <= half]
    return [r for r in rows if r["episodes"] > half]


def seed_means(seeds, set_name, score, which, figure):
    """Per seed, the mean of `figure` over its audits in the window (seeds
    with no defined value there are left out)."""
    means = []
    for rows in seeds.values():
        values = [r[figure] for r in window(rows, which)
                  if r["set"] == set_name and r["score"] == score
                  and r[figure] is not None]
        if values:
            means.append(float(np.mean(values)))
    return means


def cell(values):
    if not values:
        return "–"
    if len(values) == 1:
        return f"{values[0]:+.3f} (1 seed)"
    return f"{np.mean(values):+.3f} ± {sd(values):.3f}"


def worst1_share(job_dir):
    """(held, |W|, members, N) of the final agent's worst 1%, or None."""
    scenarios = None
    for name in ("certify.json", "members.json"):
        cert = os.path.join(job_dir, name)
        if os.path.isfile(cert):
            with open(cert) as f:
                report = json.load(f)
            scenarios = scenarios or report.get("scenarios")
            members = report.get("members")
            if members:
                return (int(members["held"]), int(members["worst1_scenarios"]),
                        int(members["distinct"]), int(report.get("scenarios", DEFAULT_SCENARIOS)))
    worst = os.path.join(job_dir, "worst1.csv")
    if os.path.isfile(worst):
        rows = read_rows(worst)
        if rows:
            return (int(rows[-1]["held"]), int(rows[-1]["worst1_scenarios"]),
                    int(rows[-1]["members"]), int(scenarios or DEFAULT_SCENARIOS))
    return None


def print_tables(audits, order, job_dirs_of):
    print("| arm | set | score | seeds | Spearman ρ, early | Spearman ρ, late |"
          " top-k overlap, early | top-k overlap, late |")
    print("|---|---|---|---|---|---|---|---|")
    for arm in order:
        seeds = audits[arm]
        for set_name in SETS:
            if not any(r["set"] == set_name for rows in seeds.values() for r in rows):
                continue
            for score in SCORES:
                cells = [cell(seed_means(seeds, set_name, score, w, f))
                         for f in ("spearman", "top_overlap") for w in ("early", "late")]
                print(f"| {arm} | {set_name} | {score} | {len(seeds)} | " + " | ".join(cells) + " |")
    shares = {}
    for arm in order:
        for seed, job in sorted(job_dirs_of(arm).items()):
            s = worst1_share(job)
            if s is not None:
                shares.setdefault(arm, []).append((seed, s))
    if not shares:
        return
    print()
    print("| arm | seeds | share of the final agent's worst 1% its buffer held |"
          " a random set of as many | per seed (held of W) |")
    print("|---|---|---|---|---|")
    for arm in order:
        if arm not in shares:
            continue
        per = shares[arm]
        values = [100 * h / w if w else 0.0 for _, (h, w, _m, _n) in per]
        chance = [100 * m / n for _, (_h, _w, m, n) in per]
        spread = f" ± {sd(values):.2f}" if len(values) > 1 else ""
        seeds = ", ".join(f"{h} of {w}" for _, (h, w, _m, _n) in per)
        print(f"| {arm} | {len(per)} | {np.mean(values):.2f}%{spread} |"
              f" {np.mean(chance):.3f}% | {seeds} |")


def print_pooled(audits, order):
    """The third table (--pooled): every audit with episodes > 0 pooled."""
    print("| set | score | audits (arms) | mean Spearman ρ | audits with ρ > 0 |"
          " arms with mean ρ > 0 | mean top-k overlap | by chance (k/n) |")
    print("|---|---|---|---|---|---|---|---|")
    for set_name in SETS:
        for score in SCORES:
            rows, arm_means = [], []
            for arm in order:
                mine = [r for seed_rows in audits[arm].values() for r in seed_rows
                        if r["set"] == set_name and r["score"] == score and r["episodes"] > 0]
                rows += mine
                rhos = [r["spearman"] for r in mine if r["spearman"] is not None]
                if rhos:
                    arm_means.append(float(np.mean(rhos)))
            if not rows:
                continue
            rhos = [r["spearman"] for r in rows if r["spearman"] is not None]
            mean_rho = f"{np.mean(rhos):+.3f}" if rhos else "–"
            positive = sum(1 for x in rhos if x > 0)
            arms_positive = sum(1 for x in arm_means if x > 0)
            overlap = np.mean([r["top_overlap"] for r in rows])
            chance = np.mean([r["k"] / r["scenarios"] for r in rows if r["scenarios"]])
            print(f"| {set_name} | {score} | {len(rows)} ({len(arm_means)}) | {mean_rho} |"
                  f" {positive} of {len(rhos)} | {arms_positive} of {len(arm_means)} |"
                  f" {overlap:.3f} | {chance:.3f} |")


def main(argv):
    pooled = "--pooled" in argv[1:]
    argv = [a for a in argv if a != "--pooled"]
    if len(argv) < 2 or not all("=" in a for a in argv[1:]):
        print(__doc__, file=sys.stderr)
        return 2
    try:
        audits, order = load(argv[1:])
    except (ArmError, AuditError, ValueError, FileNotFoundError) as e:
        sys.exit(str(e))
    dirs = {}
    for spec in argv[1:]:
        name, files = arm_files(spec, "audit.csv")
        dirs[name] = {seed: os.path.dirname(p) for seed, p in files.items()}
    print_tables(audits, order, lambda arm: dirs[arm])
    if pooled:
        print()
        print_pooled(audits, order)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
