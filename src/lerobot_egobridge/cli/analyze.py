"""``lerobot-egobridge analyze``: are a checkpoint's human and robot latents aligned?"""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_egobridge.cli.common import positive_int


def _analyze(args: argparse.Namespace) -> int:
    from lerobot_egobridge.analysis.report import analyze

    result = analyze(args.policy_path, args.robot, args.human, args.out, compare=args.compare, samples=args.samples)
    for name, m in result["metrics"].items():
        print(
            f"{name}: W2 {m['w2']:.4g} (scale-free {m['w2_scale_free']:.3f}) | kNN mixing "
            f"{m['knn_mixing']['mixing']:.2f} | DTW pair = nearest human {m['dtw_pair_agreement']['agreement']:.1%} "
            f"(chance {m['dtw_pair_agreement']['chance']:.1%}) | n = {m['n_robot']} + {m['n_human']}"
        )
    print(f"wrote {args.out}/metrics.json, tsne.png, knn.png, pairing.png")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("analyze", help="alignment evidence for a checkpoint: W2, kNN mixing, t-SNE, pseudo-pairs")
    p.add_argument("--policy.path", dest="policy_path", type=Path, required=True,
                   help="pretrained_model folder of an egobridge checkpoint")  # fmt: skip
    p.add_argument("--robot", type=Path, required=True, help="robot dataset root")
    p.add_argument("--human", type=Path, required=True, help="human dataset root")
    p.add_argument("--out", type=Path, required=True, help="folder for metrics.json and the PNGs")
    p.add_argument("--compare", type=Path, default=None, help="a second checkpoint, drawn side by side")
    p.add_argument("--samples", type=positive_int, default=256, help="robot and human frames encoded (each)")
    p.set_defaults(func=_analyze)
