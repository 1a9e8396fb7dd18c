"""Speed of the alignment step that runs on every EgoBridge training step.

Measures batched ``pairwise_dtw`` against a naive per-pair loop (side by side, same
run, values cross-checked), ``sinkhorn_plan`` on a 32 x 32 latent cost, and a full
``joint_ot_loss`` forward + backward. Prints a Markdown table.

    python benchmarks/bench_alignment.py --device cpu --threads 2
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch

from lerobot_egobridge.alignment import blur_to_epsilon, joint_ot_loss, pairwise_dtw, sinkhorn_plan, squared_distances


def naive_dtw(x: torch.Tensor, y: torch.Tensor) -> float:
    """One pair: frame costs from torch, then the textbook double loop in Python."""
    local = torch.cdist(x, y).square().tolist()
    t1, t2 = len(local), len(local[0])
    inf = float("inf")
    acc = [[inf] * (t2 + 1) for _ in range(t1 + 1)]
    acc[0][0] = 0.0
    for i in range(1, t1 + 1):
        row, above = acc[i], acc[i - 1]
        for j in range(1, t2 + 1):
            row[j] = local[i - 1][j - 1] + min(above[j], row[j - 1], above[j - 1])
    return acc[t1][t2]


def timed(fn: Callable[[], object], device: torch.device, repeats: int) -> float:
    """Median wall time in seconds over ``repeats`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def bench_dtw(device: torch.device, batch: int, naive_pairs: int, repeats: int) -> list[str]:
    rows = []
    gen = torch.Generator().manual_seed(0)
    for t in (16, 100):
        for d in (3, 6):
            x = torch.randn(batch, t, d, generator=gen).to(device)
            y = torch.randn(batch, t, d, generator=gen).to(device)
            batched = timed(lambda: pairwise_dtw(x, y), device, repeats)
            pairs = [(k // batch, k % batch) for k in range(min(naive_pairs, batch * batch))]
            xc, yc = x.cpu().double(), y.cpu().double()
            start = time.perf_counter()
            naive_values = [naive_dtw(xc[i], yc[j]) for i, j in pairs]
            naive = (time.perf_counter() - start) * batch * batch / len(pairs)
            got = pairwise_dtw(xc, yc)
            want = torch.tensor(naive_values, dtype=torch.float64)
            torch.testing.assert_close(got[[i for i, _ in pairs], [j for _, j in pairs]], want)
            note = "measured" if len(pairs) == batch * batch else f"{len(pairs)} pairs, scaled"
            rows.append(
                f"| pairwise_dtw B={batch} T={t} D={d} | {batched * 1e3:.1f} ms | "
                f"{naive * 1e3:.0f} ms ({note}) | {naive / batched:.0f}x |"
            )
    return rows


def bench_ot(device: torch.device, batch: int, latent: int, repeats: int) -> list[str]:
    rows = []
    gen = torch.Generator().manual_seed(1)
    z_h = torch.randn(batch, latent, generator=gen).to(device)
    z_r = (torch.randn(batch, latent, generator=gen) + 0.1).to(device)
    cost = squared_distances(z_h, z_r)
    span = float(cost.max() - cost.min())
    settings = (
        ("eps = 1e-2 range", 1e-2 * span),
        ("eps = 1e-3 range", 1e-3 * span),
        (f"blur 0.05 (eps {blur_to_epsilon(0.05):g})", blur_to_epsilon(0.05)),
    )
    for label, eps in settings:
        seconds = timed(lambda: sinkhorn_plan(cost, eps), device, repeats)
        plan = sinkhorn_plan(cost, eps)
        err = float((plan.sum(1) - 1 / batch).abs().max())
        rows.append(
            f"| sinkhorn_plan n=m={batch} d={latent} {label} | {seconds * 1e3:.1f} ms | max row error {err:.1e} | |"
        )
    a_h = torch.randn(batch, 16, 3, generator=gen).to(device)
    a_r = torch.randn(batch, 16, 3, generator=gen).to(device)
    z_h.requires_grad_()

    def step() -> None:
        joint_ot_loss(z_h, z_r, a_h, a_r, discount=0.1, epsilon=1e-2 * span).loss.backward()

    seconds = timed(step, device, repeats)
    rows.append(f"| joint_ot_loss fwd+bwd B={batch} d={latent} T=16 D=3, eps 1e-2 range | {seconds * 1e3:.1f} ms | | |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--latent", type=int, default=2048)
    parser.add_argument("--naive-pairs", type=int, default=128, help="pairs timed for the naive loop; scaled to B*B")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    print(f"device={device} threads={args.threads} torch={torch.__version__}\n")
    print("| operation | batched | naive per-pair loop | speed-up |")
    print("|---|---|---|---|")
    for row in bench_dtw(device, args.batch, args.naive_pairs, args.repeats):
        print(row)
    for row in bench_ot(device, args.batch, args.latent, args.repeats):
        print(row)


if __name__ == "__main__":
    main()
