#!/usr/bin/python3
"""The SCoE Q-network and DQN training step in PyTorch, timed like nn_bench.

The peer baseline for bench/nn/nn_bench.cc: the same network (SPEC 3: three
3x3 convs of 64 filters with ReLU, dense 128 ReLU, dense 6 linear, on 5x7x8
observations), the same forward batch sizes and the same training step
(target forward on s', online forward on s, MSE on the taken action,
backward, Adam). Prints one JSON object: {"name": items_per_second_median},
rates per CPU second like Google Benchmark's.
Run it with Debian's /usr/bin/python3 (python3-torch); see run.sh.
"""

import argparse
import json
import statistics
import sys
import time

import torch
from torch import nn


def make_net(padding):
    pad = 0 if padding == "valid" else 1
    h, w = 7, 8
    if padding == "valid":
        h, w = h - 6, w - 6
    return nn.Sequential(
        nn.Conv2d(5, 64, 3, padding=pad), nn.ReLU(),
        nn.Conv2d(64, 64, 3, padding=pad), nn.ReLU(),
        nn.Conv2d(64, 64, 3, padding=pad), nn.ReLU(),
        nn.Flatten(),
        nn.Linear(64 * h * w, 128), nn.ReLU(),
        nn.Linear(128, 6))


def observations(batch, gen):
    """Plane 0 a one-hot (the agent's cell), the other planes sparse 0/1."""
    obs = (torch.rand(batch, 5, 7, 8, generator=gen) < 0.2).float()
    obs[:, 0] = 0.0
    cell = torch.randint(0, 56, (batch,), generator=gen)
    obs[:, 0].view(batch, 56)[torch.arange(batch), cell] = 1.0
    return obs


def time_rate(fn, items, reps, min_time):
    """Median over `reps` repetitions of items per CPU second.

    CPU time of the process, as Google Benchmark's rates use CPU time: the
    machine is shared, and wall time would measure the neighbours. With more
    than one torch thread this counts every thread's time, i.e. throughput
    per core-second.
    """
    for _ in range(3):
        fn()
    rates = []
    for _ in range(reps):
        n = 0
        start = time.process_time()
        while True:
            fn()
            n += 1
            elapsed = time.process_time() - start
            if elapsed >= min_time:
                break
        rates.append(n * items / elapsed)
    return statistics.median(rates)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--threads", type=int, default=0,
                        help="torch.set_num_threads; 0 keeps the default")
    parser.add_argument("--jit", action="store_true",
                        help="forward via torch.jit.optimize_for_inference")
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--min-time", type=float, default=0.5)
    args = parser.parse_args()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    results = {"_threads": torch.get_num_threads(),
               "_torch": torch.__version__,
               "_jit": args.jit}

    for padding in ("valid", "same"):
        net = make_net(padding).eval()
        fwd = net
        if args.jit:
            with torch.no_grad():
                fwd = torch.jit.optimize_for_inference(torch.jit.script(net))
        for batch in (1, 32, 500):
            obs = observations(batch, gen)

            def forward():
                with torch.inference_mode():
                    return fwd(obs)

            name = "BM_Forward/same:%d/batch:%d" % (padding == "same", batch)
            results[name] = time_rate(forward, batch, args.reps,
                                      args.min_time)
            print(name, "%.0f" % results[name], file=sys.stderr)

        online = make_net(padding)
        target = make_net(padding)
        target.load_state_dict(online.state_dict())
        # Keras' epsilon, as the C++ Adam uses.
        opt = torch.optim.Adam(online.parameters(), lr=1e-4, eps=1e-7)
        batch = 32
        obs = observations(batch, gen)
        next_obs = observations(batch, gen)
        actions = torch.randint(0, 6, (batch,), generator=gen)
        rewards = (torch.rand(batch, generator=gen) < 0.1).float()

        def train_step():
            with torch.no_grad():
                targets = rewards + 0.95 * target(next_obs).max(dim=1).values
            q = online(obs).gather(1, actions.unsqueeze(1)).squeeze(1)
            loss = torch.mean((q - targets) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            return loss

        name = "BM_TrainStep/same:%d/batch:32" % (padding == "same")
        results[name] = time_rate(train_step, 1, args.reps, args.min_time)
        print(name, "%.1f" % results[name], file=sys.stderr)
    json.dump(results, sys.stdout)
    print()


if __name__ == "__main__":
    main()
