"""``lerobot-egobridge collect-pusht``, ``collect-pusht-mixture`` and ``eval-pusht``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from lerobot_egobridge.cli.common import positive_int, repo_id
from lerobot_egobridge.evaluation import DEMO_SEED


def _collect(args: argparse.Namespace) -> int:
    from lerobot_egobridge.pusht.collect import Variant, write_dataset

    variant = Variant(args.pusher, args.background, args.t_shape)
    write_dataset(Path(args.out), repo_id(args), [(variant, args.episodes)], args.seed, args.workers, args.overwrite)
    print(f"wrote {args.episodes} {variant.task} episodes to {args.out}")
    return 0


def _mixture(args: argparse.Namespace) -> int:
    from lerobot_egobridge.pusht.collect import write_mixture

    out = Path(args.out)
    n_robot, n_human = write_mixture(out, args.repo_prefix, args.scale, args.seed, args.workers, args.overwrite)
    print(f"wrote {out}/robot ({n_robot} episodes) and {out}/human ({n_human} episodes)")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from lerobot_egobridge.pusht.protocol import evaluate_checkpoint

    report = evaluate_checkpoint(
        Path(args.policy_path),
        args.pusher,
        args.background,
        args.t_shape,
        n_seeds=args.n_seeds,
        episode_length=args.episode_length,
        batch_size=args.batch_size,
        device=args.device,
        out=Path(args.out) if args.out else None,
    )
    print(
        f"{args.pusher}/{args.background}/{args.t_shape}: Mean Reward {report['mean_reward']:.4f} | "
        f"SR {report['success_rate']:.2%} | success@0.95 {report['success_95']:.2%} ({report['n_episodes']} episodes)"
    )
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--workers", type=positive_int, default=min(4, os.cpu_count() or 1), help="parallel rollout processes")
    common.add_argument("--seed", type=int, default=DEMO_SEED, help="first env seed (protocol eval seeds are 101..9999)")
    common.add_argument("--overwrite", action="store_true", help="replace --out if it exists")

    p = subparsers.add_parser("collect-pusht", parents=[common], help="expert Push-T demos of one variant as a LeRobotDataset")
    p.add_argument("--pusher", choices=("circle", "triangle"), required=True)
    p.add_argument("--background", choices=("white", "purple"), default="white")
    p.add_argument("--t-shape", choices=("original", "mirrored"), default="original")
    p.add_argument("--episodes", type=positive_int, required=True, help="successful episodes to keep")
    p.add_argument("--out", required=True, help="dataset root to create")
    p.add_argument("--repo-id", default=None, help="dataset repo id (default: local/<out name>)")
    p.set_defaults(func=_collect)

    m = subparsers.add_parser(
        "collect-pusht-mixture", parents=[common], help="the paper's Push-T data: robot (triangle) and human (circle, 4 variants)"
    )
    m.add_argument("--out", required=True, help="directory to create; gets robot/ and human/ datasets")
    m.add_argument("--scale", type=float, default=1.0, help="multiply every episode count (paper: 1.0 = 100 robot, 250 human)")
    m.add_argument("--repo-prefix", default="egobridge/pusht", help="repo ids are <prefix>_robot and <prefix>_human")
    m.set_defaults(func=_mixture)

    e = subparsers.add_parser("eval-pusht", help="evaluate a checkpoint on egobridge Push-T with the paper's 100 seeds")
    e.add_argument("--policy-path", required=True, help="pretrained_model directory of a lerobot-train checkpoint")
    e.add_argument("--pusher", choices=("circle", "triangle"), default="triangle")
    e.add_argument("--background", choices=("white", "purple"), default="white")
    e.add_argument("--t-shape", choices=("original", "mirrored"), default="original")
    e.add_argument("--n-seeds", type=int, default=100)
    e.add_argument("--episode-length", type=int, default=300)
    e.add_argument("--batch-size", type=int, default=10, help="envs rolled out together")
    e.add_argument("--device", default="cpu")
    e.add_argument("--out", help="write the JSON report here")
    e.set_defaults(func=_evaluate)
