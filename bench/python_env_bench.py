#!/usr/bin/python3
"""Steps per second of scoe_env's FactoryEnv.step from Python (one core, a
NumPy observation per step, random actions, reset when an episode ends),
against the C++ environment stepped the same way in the same run
(domain_bench's BM_EnvStepWithObservation: SmartFactoryEnv::Step plus
WriteObservation). Prints both and their ratio (docs/python.md).

    /usr/bin/python3 bench/python_env_bench.py BUILD_DIR [--steps N]
"""

import argparse
import json
import os
import subprocess
import sys
import time


def python_steps_per_s(steps, repeats):
    import numpy as np
    import scoe_env
    env = scoe_env.FactoryEnv()
    actions = np.random.default_rng(1).integers(0, 6, steps).tolist()
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=1)
        start = time.perf_counter()
        for a in actions:
            obs, reward, terminated, truncated, info = env.step(a)
            if terminated or truncated:
                env.reset()
        best = max(best, steps / (time.perf_counter() - start))
    return best


def cpp_steps_per_s(build):
    exe = os.path.join(build, "bench", "domain_bench")
    r = subprocess.run([exe, "--benchmark_filter=BM_EnvStepWithObservation$",
                        "--benchmark_repetitions=3", "--benchmark_format=json"],
                       capture_output=True, text=True, check=True)
    runs = [b for b in json.loads(r.stdout)["benchmarks"]
            if b.get("run_type") == "iteration"]
    return max(b["steps/s"] for b in runs)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("build")
    p.add_argument("--steps", type=int, default=1_000_000)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    sys.path.insert(0, os.path.join(a.build, "python"))
    py = python_steps_per_s(a.steps, a.repeats)
    cpp = cpp_steps_per_s(a.build)
    print(f"python FactoryEnv.step: {py:,.0f} steps/s (best of {a.repeats} x {a.steps:,})")
    print(f"C++ SmartFactoryEnv:    {cpp:,.0f} steps/s (domain_bench, best of 3)")
    print(f"C++ / Python: {cpp / py:.1f}x")


if __name__ == "__main__":
    main()
