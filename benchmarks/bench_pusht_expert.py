"""Success of the scripted Push-T expert on the paper's 100 protocol seeds, per (pusher, T) case.

    .venv/bin/python benchmarks/bench_pusht_expert.py [--n-seeds 100] [--cases circle/original ...]

Prints one line per case (success within 300 steps, mean reward, SR, mean steps,
seconds per episode) and a markdown table for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from lerobot_egobridge.evaluation import protocol_seeds
from lerobot_egobridge.pusht.protocol import run_actor_episodes
from lerobot_egobridge.pusht.expert import PushTExpert

CASES = ("circle/original", "circle/mirrored", "triangle/original", "triangle/mirrored")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-seeds", type=int, default=100)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    args = parser.parse_args()
    torch.set_num_threads(1)
    seeds = protocol_seeds(args.n_seeds)
    rows = []
    for case in args.cases:
        pusher, t_shape = case.split("/")
        t0 = time.perf_counter()
        res = run_actor_episodes({"pusher": pusher, "t_shape": t_shape}, seeds, PushTExpert)
        per_ep = (time.perf_counter() - t0) / len(seeds)
        row = (case, res.success_95, res.mean_reward, res.success_rate, float(np.mean(res.steps)), per_ep)
        rows.append(row)
        print(f"{case}: success(0.95)={row[1]:.2f} mean_reward={row[2]:.4f} SR={row[3]:.2f} "
              f"mean_steps={row[4]:.0f} s/episode={row[5]:.2f}", flush=True)
    print("\n| case (pusher/T) | success (cov > 0.95, <= 300 steps) | Mean Reward | SR (> 0.9) | mean steps | s / episode |")
    print("|---|---|---|---|---|---|")
    for case, s95, mr, sr, st, pe in rows:
        print(f"| {case} | {s95:.0%} | {mr:.4f} | {sr:.0%} | {st:.0f} | {pe:.2f} |")


if __name__ == "__main__":
    main()
