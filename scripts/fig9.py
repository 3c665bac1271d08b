#!/usr/bin/python3
"""Fig. 9: are SCoE's hardest scenarios hard for independently trained agents?

For every SCoE run DIR/scoe-s<seed>/suite.textproto (its 100 hardest
scenarios) and for 100 random valid scenarios (`scoe scenario sample --seed
SAMPLE_SEED --count 100`, written as a suite of the same layout), plays every
random-mode agent MODELS/random-s<seed>/model.pb on them (`scoe suite run`)
and draws the two histograms of scores (pooled over runs and agents), then
prints a markdown table: per agent, how many of each SCoE suite's scenarios
it passes, and how many of the random ones.

Usage: /usr/bin/python3 scripts/fig9.py DIR MODELS OUT.png [SCOE_BIN] [SAMPLE_SEED]
  DIR: results directories (scoe-s<seed>/suite.textproto)
  MODELS: directories random-s<seed>/model.pb (the models are not committed)
  SCOE_BIN defaults to build/client/scoe; SAMPLE_SEED to 9009.
"""
import glob
import json
import os
import re
import subprocess
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LINE = re.compile(r"^(pass|FAIL)\s+(\S+)\s+score\s+(-?\d+)\s+optimum\s+(-?\d+)")


def play(scoe, suite, model):
    r = subprocess.run([scoe, "suite", "run", "--suite", suite, "--model", model],
                       capture_output=True, text=True)
    if r.returncode not in (0, 1):
        sys.exit(f"scoe suite run failed on {suite}: {r.stderr}")
    out = [LINE.match(l) for l in r.stdout.splitlines()]
    return [(m.group(1) == "pass", int(m.group(3))) for m in out if m]


def random_suite(scoe, template, seed, path):
    head = open(template).read().split("\ncases {")[0]
    head = re.sub(r'name: ".*"', f'name: "100 random valid scenarios, seed {seed}"', head)
    cells = subprocess.run([scoe, "scenario", "sample", "--seed", str(seed), "--count", "100"],
                           capture_output=True, text=True, check=True).stdout.split()
    with open(path, "w") as f:
        f.write(head + "\n")
        for c in cells:
            solve = subprocess.run([scoe, "solve", "--scenario", c],
                                   capture_output=True, text=True, check=True).stdout
            opt = json.loads(solve)["score"]
            f.write(f'cases {{\n  scenario: "{c}"\n  fitness: 0\n  optimum: {opt}\n}}\n')


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    root, models, out = sys.argv[1:4]
    scoe = sys.argv[4] if len(sys.argv) > 4 else "build/client/scoe"
    seed = int(sys.argv[5]) if len(sys.argv) > 5 else 9009
    suites = sorted(glob.glob(os.path.join(root, "scoe-s*", "suite.textproto")))
    agents = sorted(glob.glob(os.path.join(models, "random-s*", "model.pb")))
    if not suites or not agents:
        sys.exit(f"need {root}/scoe-s*/suite.textproto and {models}/random-s*/model.pb")
    tmp = tempfile.mkdtemp()
    rnd = os.path.join(tmp, "random.textproto")
    random_suite(scoe, suites[0], seed, rnd)
    name = lambda p: os.path.basename(os.path.dirname(p))
    hard, easy = [], []
    header = "| agent | " + " | ".join(f"{name(s)} hardest: passed" for s in suites) + \
        " | 100 random: passed |"
    rows = [header, "|" + "---|" * (len(suites) + 2)]
    for a in agents:
        cells = []
        for s in suites:
            r = play(scoe, s, a)
            hard += [x[1] for x in r]
            cells.append(f"{sum(x[0] for x in r)} of {len(r)}")
        r = play(scoe, rnd, a)
        easy += [x[1] for x in r]
        cells.append(f"{sum(x[0] for x in r)} of {len(r)}")
        rows.append(f"| {name(a)} | " + " | ".join(cells) + " |")
    fig, ax = plt.subplots(figsize=(7, 4.2))
    bins = np.linspace(min(hard + easy), max(hard + easy), 40)
    ax.hist(easy, bins=bins, alpha=0.6, color="tab:blue",
            label=f"100 random scenarios ({len(agents)} agents)")
    ax.hist(hard, bins=bins, alpha=0.6, color="tab:red",
            label=f"SCoE's 100 hardest, {len(suites)} runs ({len(agents)} agents)")
    ax.set_xlabel("score of an independently trained (random-mode) agent")
    ax.set_ylabel("episodes")
    ax.set_title("Fig. 9: SCoE's hardest scenarios against random ones")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("\n".join(rows))
    print(f"\nmean score: SCoE hardest {np.mean(hard):.1f}, random {np.mean(easy):.1f}")


if __name__ == "__main__":
    main()
