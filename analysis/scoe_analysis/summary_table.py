"""Per-job figures of one or more arms, from each job's summary.txt.

Prints a markdown table, one row per job (arm by arm, seeds in order):
final test success, mean score and optimality gap, and the seconds of
training, generations and test snapshots.

Usage: python3 -m scoe_analysis.summary_table NAME=DIR[:FILTER] ...
"""
import os
import sys

from scoe_analysis.loader import ArmError, arm_files, read_summary


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    print("| job | final success | final mean score | final gap | training s |"
          " generations s | snapshots s |")
    print("|---|---|---|---|---|---|---|")
    for spec in argv[1:]:
        try:
            name, files = arm_files(spec, "summary.txt")
        except (ArmError, ValueError) as e:
            sys.exit(str(e))
        for seed in sorted(files):
            s = read_summary(os.path.dirname(files[seed]))
            print(f"| {name}, seed {seed} | {100 * float(s['final_success_rate']):.1f}% | "
                  f"{float(s['final_mean_score']):.1f} | {float(s['final_mean_gap']):.1f} | "
                  f"{float(s['train_seconds']):.0f} | {float(s['generation_seconds']):.0f} | "
                  f"{float(s['snapshot_seconds']):.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
