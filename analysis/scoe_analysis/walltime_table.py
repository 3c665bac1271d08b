"""Pairs run side by side, per seed, at equal wall time.

BASE and OTHER are arms (NAME=DIR[:FILTER]) whose jobs of a seed ran side
by side under the same load. Per seed: each job's whole-job time (the last
snapshot's train_seconds: training, re-evaluation and generations) and
their ratio, the episodes OTHER had trained at BASE's whole-job time, and
both jobs' test success there (scoe_analysis.arms.add_equal). No test: a
reading per pair.

Usage: python3 -m scoe_analysis.walltime_table BASE=DIR[:FILTER] OTHER=DIR[:FILTER]
"""
import sys

from scoe_analysis.arms import add_equal, load_arm
from scoe_analysis.loader import ArmError


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    try:
        arms = [load_arm(a) for a in argv[1:]]
        add_equal(arms, "time", "walltime_table")
    except (ArmError, ValueError) as e:
        sys.exit(str(e))
    (base_name, base), (name, other) = arms
    print(f"| seed | whole-job s, {name} / {base_name} | {name}'s episodes at "
          f"{base_name}'s time | success at equal wall time, {name} / {base_name} |")
    print("|---|---|---|---|")
    for seed in sorted(other):
        o, b = other[seed], base[seed]
        print(f"| {seed} | {o['time'][-1]:.1f} / {b['time'][-1]:.1f} "
              f"({o['time'][-1] / b['time'][-1]:.2f}x) | {o['time_episodes']:,.0f} | "
              f"{o['time_success']:.1f}% / {b['time_success']:.1f}% |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
