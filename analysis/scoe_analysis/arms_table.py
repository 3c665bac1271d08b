"""Compare arms of an experiment over seeds from sweep results directories.

Each ARM is NAME=DIR[:FILTER]: DIR is a `scoe sweep results`/`sweep run`
directory (one sub-directory per job, named by its axis values, e.g.
`mode=scoe,seed=3`, each with curve.csv); FILTER is a comma-separated list
of axis=value pairs a job's directory name must contain (e.g. mode=random).
The seed is read from the `seed=N` part of the name (scoe_analysis.loader).

Prints a markdown table: per arm, test success at the last snapshot and
averaged over the last 4 snapshots, and the mean score, as mean +- sd over
seeds (with the per-seed values); then every arm against the first one with
Welch's t-test (scoe_analysis.stats) and a bootstrap 95% interval (10,000 resamples,
seed 0) of the difference. Last, the swing of each arm: the mean absolute
change of test success from one snapshot to the next over the second half
of training (in points; a curriculum that makes the agent forget what the
previous round taught it swings), against the first arm the same way
(bootstrap seed 1, so the tables above do not depend on it).

With --equal-time, the first table also has each job's test success and
mean score at equal wall time: at its last snapshot whose elapsed time is
within the whole-job time of the first arm's job of the same seed, and the
episodes it had trained there. A job's elapsed time at a snapshot is curve.csv's
`train_seconds`: training, re-evaluation and generations so far (a SCoE
job's generations are charged), not the test snapshots (in neither mode).
Wall times are only comparable between jobs that ran under the same load,
e.g. side by side; the episodes are shown, not tested. The figures at equal
wall time are compared with the first arm's in a table of their own
(bootstrap seed 2), so the other tables are the same with or without it.

With --equal-steps, the same at equal experience: at the job's last
snapshot within the first arm's same-seed total of environment steps
(train.csv's `steps`, summed over the episodes before the snapshot). It
does not depend on the machine's load, but charges neither generations
nor anything else that is not a training step. Both options together give
both; their comparisons share one table.

Usage: python3 -m scoe_analysis.arms_table [--equal-time] [--equal-steps] NAME=DIR[:FILTER] NAME=DIR[:FILTER] ...
  e.g. random=out/base:mode=random scoe=out/base:mode=scoe variant=out/variant
"""
import sys

import numpy as np

from scoe_analysis.arms import add_equal, load_arm
from scoe_analysis.loader import ArmError
from scoe_analysis.stats import bootstrap_ci, sd, test_cell


def cell(values):
    v = np.array(values)
    return f"{v.mean():.1f} ± {sd(v):.1f} ({' / '.join(f'{x:.1f}' for x in v)})"


def print_differences(arms, keys, rng):
    """A table of every arm's figures minus the first arm's, with tests."""
    base_name, base = arms[0]
    print(f"| arm − {base_name} | figure | difference, bootstrap 95% CI | Welch t, p |")
    print("|---|---|---|---|")
    for name, runs in arms[1:]:
        for k, label in keys:
            a = np.array([runs[s][k] for s in sorted(runs)])
            b = np.array([base[s][k] for s in sorted(base)])
            test = test_cell(a, b)
            lo, hi = bootstrap_ci(a, b, rng)
            print(f"| {name} | {label} | {a.mean() - b.mean():+.1f} "
                  f"[{lo:+.1f}, {hi:+.1f}] | {test} |")


def main(argv):
    options = {"--equal-time": ("time", "equal wall time"),
               "--equal-steps": ("steps", "equal steps")}
    clocks = [options[a] for a in argv[1:] if a in options]
    specs = [a for a in argv[1:] if a not in options]
    if len(specs) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        arms = [load_arm(a) for a in specs]
    except (ArmError, ValueError) as e:
        sys.exit(str(e))
    keys = [("final", "success %, final"), ("last4", "success %, last 4 snapshots"),
            ("score", "mean score, final")]
    shown, timed = list(keys), []
    for clock, label in clocks:
        try:
            add_equal(arms, clock, f"--equal-{clock}")
        except ArmError as e:
            sys.exit(str(e))
        pair = [(f"{clock}_success", f"success %, {label}"),
                (f"{clock}_score", f"mean score, {label}")]
        timed += pair
        shown += pair + [(f"{clock}_episodes", f"episodes at {label}")]
    print("| arm | seeds | " + " | ".join(k[1] for k in shown) + " |")
    print("|---" * (len(shown) + 2) + "|")
    for name, runs in arms:
        seeds = sorted(runs)
        print(f"| {name} | {','.join(map(str, seeds))} | " + " | ".join(
            cell([runs[s][k] for s in seeds]) for k, _ in shown) + " |")
    print()
    base_name, base = arms[0]
    print_differences(arms, keys, np.random.default_rng(0))
    if timed:
        print()
        print_differences(arms, timed, np.random.default_rng(2))
    print()
    rng = np.random.default_rng(1)
    print("| arm | swing, points per snapshot (second half) | "
          f"− {base_name}, bootstrap 95% CI | Welch t, p |")
    print("|---|---|---|---|")
    b = np.array([base[s]["swing"] for s in sorted(base)])
    for name, runs in arms:
        a = np.array([runs[s]["swing"] for s in sorted(runs)])
        if name == base_name:
            print(f"| {name} | {cell(a)} | – | – |")
            continue
        test = test_cell(a, b)
        lo, hi = bootstrap_ci(a, b, rng)
        print(f"| {name} | {cell(a)} | {a.mean() - b.mean():+.1f} "
              f"[{lo:+.1f}, {hi:+.1f}] | {test} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
