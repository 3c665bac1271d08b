"""The arms of an experiment: per seed, the figures every arms table reads.

An arm is NAME=DIR[:FILTER] (scoe_analysis.loader.arm_files). load_arm
reads each job's curve.csv (and train.csv for the steps); add_equal reads
every job at its first arm's same-seed total of wall time or steps.
"""
import os

import numpy as np

from scoe_analysis.loader import ArmError, arm_files, read_rows


def load_arm(spec):
    name, files = arm_files(spec, "curve.csv")
    runs = {}
    for seed, path in files.items():
        rows = read_rows(path)
        success = [100 * float(r["success_rate"]) for r in rows]
        score = [float(r["mean_score"]) for r in rows]
        episodes = [float(r["episodes"]) for r in rows]
        half = [x for e, x in zip(episodes, success) if e >= episodes[-1] / 2]
        runs[seed] = {
            "final": success[-1],
            "last4": sum(success[-4:]) / len(success[-4:]),
            "score": score[-1],
            "swing": float(np.mean(np.abs(np.diff(half)))) if len(half) > 1 else 0.0,
            "success_curve": success,
            "score_curve": score,
            "episodes": episodes,
            "time": [float(r["train_seconds"]) for r in rows],
            "steps": steps_at(os.path.join(os.path.dirname(path), "train.csv"),
                              episodes),
        }
    return name, runs


def steps_at(train_csv, episodes):
    """Environment steps trained on by each snapshot (train.csv's `steps`)."""
    if not os.path.isfile(train_csv):
        return None
    cumulative = np.cumsum([0] + [int(r["steps"]) for r in read_rows(train_csv)])
    return [float(cumulative[min(int(e), len(cumulative) - 1)]) for e in episodes]


def add_equal(arms, clock, option):
    """Each job's figures at its first arm's same-seed total of `clock`."""
    base_name, base = arms[0]
    for name, runs in arms:
        for seed, run in runs.items():
            if seed not in base:
                raise ArmError(f"{option}: arm {name} has seed {seed}, "
                               f"arm {base_name} does not")
            if run[clock] is None or base[seed][clock] is None:
                raise ArmError(f"{option}: arm {name} or {base_name}, seed {seed}, "
                               "has no train.csv")
            budget = base[seed][clock][-1] * (1 + 1e-9)
            within = [i for i, t in enumerate(run[clock]) if t <= budget]
            i = within[-1] if within else 0
            run[f"{clock}_success"] = run["success_curve"][i]
            run[f"{clock}_score"] = run["score_curve"][i]
            run[f"{clock}_episodes"] = run["episodes"][i]
