"""How far a simulated demo's stored frames are from what the simulator renders at evaluation.

Renders one scripted ViperX expert episode, writes it through ``datasets.writer`` twice (a
recording's h264 defaults, and ``rendered=True`` as collect-pusht / collect-viperx do), decodes
every frame back with LeRobotDataset and prints, per setting and camera, the mean and max absolute
error against the renders (images in [0, 1]) and the video bytes. Prints a Markdown table.

    MUJOCO_GL=osmesa python benchmarks/sim_frame_fidelity.py --height 48 --width 64
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--seed", type=int, default=7777)
    parser.add_argument("--quadrant", type=int, default=0)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "osmesa")

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_egobridge.datasets.writer import new_dataset, save_episode
    from lerobot_egobridge.viperx.collect import demo_frame
    from lerobot_egobridge.viperx.env import ViperXEnv
    from lerobot_egobridge.viperx.experts import run_expert_episode
    from lerobot_egobridge.viperx.rig import CAMERAS, FPS, robot_features

    env = ViperXEnv(observation_height=args.height, observation_width=args.width)
    frames: list[dict] = []

    keep = lambda o, a, i: frames.append(demo_frame(o, a, i, "robot", "fidelity"))  # noqa: E731
    if not run_expert_episode(env, args.seed, {"quadrant": args.quadrant}, on_step=keep):
        raise SystemExit(f"the expert failed seed {args.seed}; pick another --seed")
    print(f"{len(frames)} frames at {args.height}x{args.width}, seed {args.seed}\n")
    print("| video | camera | mean abs error | max abs error | KiB |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for rendered in (False, True):
            root = Path(tmp) / f"rendered_{rendered}"
            with new_dataset("local/fidelity", FPS, robot_features((args.height, args.width)), root, "viperx_robot",
                             rendered=rendered) as dataset:  # fmt: skip
                for frame in frames:
                    dataset.add_frame(dict(frame))  # add_frame consumes its dict
                save_episode(dataset)
            stored = LeRobotDataset("local/fidelity", root=root)
            label = "rendered=True (4:4:4, crf 0)" if rendered else "recording default (4:2:0, crf 30)"
            for cam in CAMERAS:
                key = f"observation.images.{cam}"
                decoded = np.stack([stored[i][key].permute(1, 2, 0).numpy() for i in range(len(frames))])
                raw = np.stack([f[key] for f in frames]) / 255.0
                err = np.abs(decoded - raw)
                size = sum(p.stat().st_size for p in (root / "videos" / key).rglob("*.mp4")) / 1024
                print(f"| {label} | {cam} | {err.mean():.4f} | {err.max():.3f} | {size:.0f} |")


if __name__ == "__main__":
    main()
