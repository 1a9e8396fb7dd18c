"""Mean Reward of Target Only (robot demos alone) against training steps, on the Push-T protocol.

Trains once with stock lerobot-train at a preset, saving a checkpoint every ``--every`` steps,
then evaluates each checkpoint in-distribution (triangle / white / original) on the first
``--seeds`` protocol seeds with 95% bootstrap intervals, beside the hold-still reference.
Writes ``curve.json``, ``curve.md`` and ``curve.png`` under ``--out``; a rerun skips a finished
training run and finished evaluations (an interrupted training run must be removed first).

    OMP_NUM_THREADS=1 python benchmarks/pusht_learning_curve.py --data outputs/curve/data --out outputs/curve \\
        --steps 6000 --every 1000 --seeds 20
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="collect-pusht output (robot demos) to create or reuse")
    parser.add_argument("--episodes", type=int, default=100, help="robot demos when --data is created (paper: 100)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--preset", default="egobridge_pusht_cpu")
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--train-arg", action="append", default=[],
                        help="an extra lerobot-train argument, e.g. --train-arg=--policy.optimizer_lr=0.0003 "
                             "(repeatable)")
    args = parser.parse_args()
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.data.exists():
        subprocess.run([str(BIN / "lerobot-egobridge"), "collect-pusht", "--pusher", "triangle", "--episodes",
                        str(args.episodes), "--out", str(args.data), "--repo-id", "local/pusht_robot"], check=True, env=env)  # fmt: skip

    from lerobot_egobridge.presets import preset_path

    run_dir = args.out / "train"
    timing = args.out / "train_time.json"
    if not (run_dir / "checkpoints" / f"{args.steps:06d}").is_dir():
        start = time.time()
        with (args.out / "train.log").open("w") as log:
            subprocess.run([str(BIN / "lerobot-train"), f"--config_path={preset_path(args.preset)}",
                            "--dataset.repo_id=local/pusht_robot", f"--dataset.root={args.data}",
                            "--policy.alignment=none", f"--steps={args.steps}", f"--save_freq={args.every}",
                            f"--batch_size={args.batch_size}", f"--log_freq={max(1, args.every // 4)}",
                            f"--output_dir={run_dir}", *args.train_arg],
                           check=True, env=env, stdout=log, stderr=subprocess.STDOUT)  # fmt: skip
        wall = time.time() - start
        timing.write_text(json.dumps({"train_wall_s": round(wall, 1), "steps_per_s": round(args.steps / wall, 3)}))

    from lerobot_egobridge.evaluation import evaluate_policy, protocol_seeds
    from lerobot_egobridge.pusht.config import EgoBridgePushtEnvConfig
    from lerobot_egobridge.pusht.protocol import HoldStill, run_actor_episodes

    seeds = protocol_seeds(args.seeds)
    env_cfg = EgoBridgePushtEnvConfig(pusher="triangle")
    curve = []
    for step in range(args.every, args.steps + 1, args.every):
        report = args.out / f"eval_{step:06d}.json"
        if not report.is_file():
            ckpt = run_dir / "checkpoints" / f"{step:06d}" / "pretrained_model"
            report.write_text(json.dumps(evaluate_policy(str(ckpt), env_cfg, seeds).summary()))
        curve.append({"step": step, **json.loads(report.read_text())})
    still = run_actor_episodes({"pusher": "triangle"}, seeds, HoldStill, progress=False).summary()
    result = {"preset": args.preset, "train_args": args.train_arg, "data": str(args.data),
              "batch_size": args.batch_size, "seeds": args.seeds,
              "training": json.loads(timing.read_text()) if timing.is_file() else {}, "hold_still": still,
              "curve": curve}  # fmt: skip
    (args.out / "curve.json").write_text(json.dumps(result, indent=1))
    lines = [f"Target Only, preset `{' '.join([args.preset, *args.train_arg])}`, batch {args.batch_size}, "
             f"in-distribution, {args.seeds} protocol seeds (Mean Reward: 95% bootstrap CI; SR: 95% Wilson)", "",
             "| step | Mean Reward | SR |", "|---|---|---|"]  # fmt: skip
    for row in [*curve, {"step": "hold still", **still}]:
        lo, hi = row["mean_reward_ci"]
        slo, shi = row["success_rate_ci"]
        lines.append(f"| {row['step']} | {row['mean_reward']:.3f} [{lo:.3f}, {hi:.3f}] | "
                     f"{100 * row['success_rate']:.0f}% [{100 * slo:.0f}, {100 * shi:.0f}] |")  # fmt: skip
    (args.out / "curve.md").write_text("\n".join(lines) + "\n")

    from curve_plot import plot_curve  # benchmarks/ is on sys.path when a script of it runs

    plot_curve(curve, "mean_reward", "Target Only", "Mean Reward (in-distribution)",
               [(still["mean_reward"], "hold still", {"color": "gray", "ls": ":"}),
                (0.5555, "paper Target Only (130k steps)", {"color": "black", "ls": "--", "lw": 0.8})],
               args.out / "curve.png")  # fmt: skip
    print((args.out / "curve.md").read_text())


if __name__ == "__main__":
    main()
