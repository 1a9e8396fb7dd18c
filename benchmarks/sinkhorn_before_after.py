"""This checkout's Sinkhorn solver against an earlier one, interleaved in one process on the same inputs.

Two measurements, one thread: (1) ``sinkhorn_plan`` alone on 32 x 32 costs of random LayerNorm latents (the
ViperX preset's latent size) at the preset's blur, where near ties make the solver iterate long, and at the
diagnostics' looser setting; (2) a whole co-trained EgoBridge forward + backward at the ViperX cpu preset
(``bench_train_step``'s random inputs), with either solver. Prints the medians and the largest plan difference.

    git show a156f0c:src/lerobot_egobridge/alignment/sinkhorn.py > /tmp/sinkhorn_old.py
    OMP_NUM_THREADS=1 python benchmarks/sinkhorn_before_after.py --old /tmp/sinkhorn_old.py
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time
from pathlib import Path

import torch

import lerobot_egobridge.alignment.diagnostics as diagnostics
import lerobot_egobridge.alignment.losses as losses
import lerobot_egobridge.alignment.sinkhorn as current
from lerobot_egobridge.alignment.costs import squared_distances

from bench_train_step import RIGS, batch, build, timed  # benchmarks/ is on sys.path when a script of it runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", type=Path, required=True, help="an earlier alignment/sinkhorn.py")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    spec = importlib.util.spec_from_file_location("sinkhorn_old", args.old)
    old = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(old)
    solvers = {"earlier": old.sinkhorn_plan, "this checkout": current.sinkhorn_plan}

    print("| cost (32 x 32) | epsilon | " + " | ".join(solvers) + " | max plan difference |")
    print("|---|---|" + "---|" * len(solvers) + "---|")
    gen = torch.Generator().manual_seed(0)
    for trial in range(3):
        z = [torch.nn.functional.layer_norm(torch.randn(32, 256, generator=gen) * 0.3 + torch.randn(1, 256, generator=gen),
                                            (256,)) for _ in range(2)]  # fmt: skip
        cost = squared_distances(*z)
        for eps in (current.blur_to_epsilon(0.05), 1e-3 * float(cost.max())):
            ms = [timed(lambda s=s: s(cost, eps), args.repeats) * 1000 for s in solvers.values()]
            diff = float((old.sinkhorn_plan(cost, eps) - current.sinkhorn_plan(cost, eps)).abs().max())
            print(f"| latents {trial} | {eps:.3g} | " + " | ".join(f"{m:.1f} ms" for m in ms) + f" | {diff:.1e} |")

    rig = RIGS["viperx"]
    policy, b = build("egobridge_viperx_cpu", rig)
    policy.train()
    data = batch(policy, rig, b)

    def step() -> None:
        policy.zero_grad()
        policy.forward(data)[0].backward()

    times: dict[str, list[float]] = {name: [] for name in solvers}
    for _ in range(args.repeats + 1):  # interleaved, so both see the same machine
        for name, solver in solvers.items():
            losses.sinkhorn_plan = diagnostics.sinkhorn_plan = solver
            start = time.perf_counter()
            step()
            times[name].append(time.perf_counter() - start)
    print(f"\nco-trained EgoBridge step, egobridge_viperx_cpu (B={b} + {b}), forward + backward, median of "
          f"{args.repeats} after a warm-up: " + ", ".join(f"{n} {statistics.median(t[1:]) * 1000:.0f} ms"
                                                         for n, t in times.items()))  # fmt: skip


if __name__ == "__main__":
    main()
