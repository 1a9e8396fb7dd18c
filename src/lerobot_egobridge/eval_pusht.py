"""`lerobot-egobridge eval-pusht`: a LeRobot checkpoint under the paper's Push-T protocol.

lerobot-eval seeds episodes with consecutive integers; the paper uses 100 seeds drawn
from [101, 9999] by ``default_rng(42)`` (see ``envs/eval_protocol.py``). This verb runs
lerobot-eval's own rollout on exactly those seeds and writes Mean Reward, SR (> 0.9)
and gym-pusht's 0.95 success, with the per-episode values, as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

from lerobot_egobridge.cli import CliError


def _run(args: argparse.Namespace) -> int:
    from lerobot_egobridge.envs.eval_protocol import evaluate_policy, protocol_seeds
    from lerobot_egobridge.envs.pusht_config import EgoBridgePushtEnv

    ckpt = Path(args.policy_path)
    if not (ckpt / "config.json").is_file():
        raise CliError(f"{ckpt}: no config.json; pass a pretrained_model directory saved by lerobot-train")
    if args.n_seeds < 1 or args.n_seeds > 9899:
        raise CliError(f"--n-seeds: must be in [1, 9899], got {args.n_seeds}")
    env_cfg = EgoBridgePushtEnv(
        pusher=args.pusher, background=args.background, t_shape=args.t_shape, episode_length=args.episode_length
    )
    seeds = protocol_seeds(args.n_seeds)
    result = evaluate_policy(str(ckpt), env_cfg, seeds, batch_size=args.batch_size, device=args.device)
    report = {
        "policy_path": str(ckpt),
        "env": {"pusher": args.pusher, "background": args.background, "t_shape": args.t_shape},
        "protocol": f"{args.n_seeds} seeds from np.random.default_rng(42).choice(np.arange(101, 10000), replace=False)",
        **result.to_dict(),
    }
    s = result.summary()
    print(
        f"{env_cfg.pusher}/{env_cfg.background}/{env_cfg.t_shape}: Mean Reward {s['mean_reward']:.4f} | "
        f"SR {s['success_rate']:.2%} | success@0.95 {s['success_95']:.2%} ({s['n_episodes']} episodes)"
    )
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
        with os.fdopen(fd, "w") as f:
            json.dump(report, f, indent=2)
        os.replace(tmp, out)
    return 0


def add_parser(subparsers) -> None:
    """Register ``eval-pusht``."""
    p = subparsers.add_parser("eval-pusht", help="evaluate a checkpoint on egobridge Push-T with the paper's 100 seeds")
    p.add_argument("--policy-path", required=True, help="pretrained_model directory of a lerobot-train checkpoint")
    p.add_argument("--pusher", choices=("circle", "triangle"), default="triangle")
    p.add_argument("--background", choices=("white", "purple"), default="white")
    p.add_argument("--t-shape", choices=("original", "mirrored"), default="original")
    p.add_argument("--n-seeds", type=int, default=100)
    p.add_argument("--episode-length", type=int, default=300)
    p.add_argument("--batch-size", type=int, default=10, help="envs rolled out together")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", help="write the JSON report here")
    p.set_defaults(func=_run)
