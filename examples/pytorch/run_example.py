"""Certify your own agent, end to end: trains the small PyTorch DQN of dqn.py
through scoe_env, exports it with torch.onnx.export, then lets the project
judge it with its own tools, which never saw it:

  1. `scoe certify --onnx model.onnx`: every valid scenario (229,765) against
     the exact optimum, with SCoE seed 1's hardest scenarios located in it;
  2. `scoe suite run --onnx model.onnx`: the suites five SCoE runs evolved
     (experiments/paired-standard), and the same 100 random scenarios Fig. 9
     uses (`scoe scenario sample --seed 9009 --count 100`) as a suite file;
  3. the same suites played by the PyTorch network itself through scoe_env,
     to show the exported model is the trained one.

    /usr/bin/python3 examples/pytorch/run_example.py --bin build --out out/pytorch

Writes model.onnx, model.pt, certify.json, the suites' outputs and
summary.json into --out, and prints the table of the README's "Certify your
own agent".
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SUITES = os.path.join(REPO, "experiments", "paired-standard", "results")
RANDOM_SEED, RANDOM_COUNT = 9009, 100  # Fig. 9's random scenarios


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin", required=True,
                   help="the build directory (client/scoe, python/scoe_env)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--episodes", type=int, default=3000,
                   help="training episodes (default 3000)")
    p.add_argument("--seed", type=int, default=1, help="training seed (default 1)")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads for training (default 1)")
    return p.parse_args(argv)


def run(cmd, out_file=None, ok_codes=(0,)):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode not in ok_codes:
        sys.exit(f"{' '.join(cmd)} exited {r.returncode}:\n{r.stderr}")
    if out_file:
        with open(out_file, "w") as f:
            f.write(r.stdout)
    return r.stdout


def suite_cases(path):
    """(header text before the first case, scenarios in order) of a suite."""
    text = open(path).read()
    head = text[: text.index("cases {")]
    return head, re.findall(r'scenario: "([^"]+)"', text)


def parse_suite_output(text):
    """{scenario: (passed, score)} from `scoe suite run` lines
    "pass 3,5;4,2;4,3;5,1  score 1650  optimum 1762  steps 38"."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"(pass|FAIL)\s+(\S+)\s+score\s+(-?\d+)", line)
        if m:
            out[m.group(2)] = (m.group(1) == "pass", int(m.group(3)))
    return out


def main(argv=None):
    args = parse_args(argv)
    sys.path.insert(0, os.path.join(os.path.abspath(args.bin), "python"))
    import torch
    import dqn
    import scoe_env

    torch.set_num_threads(args.threads)
    scoe = os.path.join(args.bin, "client", "scoe")
    os.makedirs(args.out, exist_ok=True)
    t0 = time.monotonic()
    summary = {"episodes": args.episodes, "seed": args.seed}

    cfg = dqn.Config(episodes=args.episodes, seed=args.seed)
    net, record = dqn.train(cfg, log=lambda s: print(s, flush=True))
    summary["training"] = record
    onnx_path = os.path.join(args.out, "model.onnx")
    torch.save(net.state_dict(), os.path.join(args.out, "model.pt"))
    dqn.export_onnx(net, scoe_env.FactoryEnv().observation_space.shape, onnx_path)

    # 1. The whole space.
    t = time.monotonic()
    hardest = os.path.join(SUITES, "mode=scoe,seed=1", "hardest.csv")
    report = json.loads(run([scoe, "certify", "--onnx", onnx_path, "--json",
                             "--hardest", hardest],
                            os.path.join(args.out, "certify.json")))
    summary["certify"] = {k: report[k] for k in (
        "scenarios", "successes", "failed", "success_rate", "loop_cuts")}
    summary["certify"]["mean_score"] = report["score"]["mean"]
    summary["certify"]["mean_gap"] = report["gap"]["mean"]
    summary["certify"]["hardest_rows"] = report["hardest"]["count"]
    summary["certify"]["hardest_in_worst1"] = report["hardest"]["in_worst1"]
    summary["certify"]["seconds"] = time.monotonic() - t

    # 2 and 3. The evolved suites and the random scenarios, in C++ and torch.
    random_ids = scoe_env.default_space().sample(seed=RANDOM_SEED, count=RANDOM_COUNT)
    random_scenarios = [scoe_env.default_space().scenario(i) for i in random_ids]
    suites = []
    header = None
    for s in range(1, 6):
        path = os.path.join(SUITES, f"mode=scoe,seed={s}", "suite.textproto")
        header, scenarios = suite_cases(path)
        suites.append((f"SCoE seed {s}'s 100 hardest", path, scenarios))
    random_suite = os.path.join(args.out, "random-suite.textproto")
    with open(random_suite, "w") as f:
        f.write(re.sub(r'name: "[^"]*"',
                       f'name: "scoe scenario sample --seed {RANDOM_SEED} '
                       f'--count {RANDOM_COUNT}"', header, count=1))
        for sc in random_scenarios:
            f.write(f'cases {{\n  scenario: "{sc}"\n}}\n')
    suites.append((f"{RANDOM_COUNT} random scenarios", random_suite, random_scenarios))

    summary["suites"] = []
    net.eval()
    for name, path, scenarios in suites:
        slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
        cpp = parse_suite_output(run(
            [scoe, "suite", "run", "--suite", path, "--onnx", onnx_path],
            os.path.join(args.out, f"suite-{slug}.txt"), ok_codes=(0, 1)))
        torch_results = dqn.play(net, scenarios)
        agree = sum(cpp[sc] == (ok, score)
                    for sc, (ok, score) in zip(scenarios, torch_results))
        summary["suites"].append({
            "name": name, "cases": len(scenarios),
            "passed": sum(ok for ok, _ in cpp.values()),
            "mean_score": sum(sc for _, sc in cpp.values()) / len(cpp),
            "torch_passed": sum(ok for ok, _ in torch_results),
            "torch_agrees": agree})
    summary["seconds"] = time.monotonic() - t0
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)

    c = summary["certify"]
    print(f"\ntrained {args.episodes} episodes (seed {args.seed}) in "
          f"{record['seconds']:.0f} s: {record['actions']} actions, "
          f"{record['gradient_steps']} gradient steps")
    print(f"certify: {c['successes']} of {c['scenarios']} scenarios finished "
          f"({100 * c['success_rate']:.2f}%, {c['failed']} failed), mean score "
          f"{c['mean_score']:.1f}, mean gap {c['mean_gap']:.1f}; "
          f"{c['hardest_in_worst1']} of SCoE seed 1's {c['hardest_rows']} hardest "
          f"in the agent's worst 1%; {c['seconds']:.0f} s")
    print(f"\n{'suite':<28} {'passed (scoe, ONNX)':>20} {'mean score':>11} "
          f"{'passed (torch)':>15}")
    for s in summary["suites"]:
        print(f"{s['name']:<28} {s['passed']:>14} of {s['cases']:<3} "
              f"{s['mean_score']:>11.1f} {s['torch_passed']:>15}")
    print(f"\n(all in {summary['seconds']:.0f} s; files in {args.out})")
    return summary


if __name__ == "__main__":
    main()
