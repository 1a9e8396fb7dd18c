"""How a ViperX quadrant checkpoint's episodes end: placed, lifted and held up, lifted and set down off
the pad, or never lifted; and at which step the successes came.

Rolls the checkpoint out on the first ``--seeds`` protocol seeds of the seen quadrants 0-2 (or
``--quadrants``), ``--batch`` envs at a time as the study's evaluation does, for ``--episode-length``
steps, and tracks the cube: success step (``info["is_success"]``, first step), highest lift above its
resting height, height and horizontal travel at the end. LeRobot's vector env resets an episode inside the
step that ends it, so "the end" is the cube after the episode's second-to-last step. Episodes run past the
study's 250 steps show whether its episode length cuts successes off. Prints a Markdown table; ``--out`` keeps every episode.

    MUJOCO_GL=osmesa OMP_NUM_THREADS=1 python benchmarks/viperx_failure_modes.py \\
        --checkpoint outputs/viperx_study/cpu/train/target_only/checkpoints/last/pretrained_model \\
        --seeds 50 --episode-length 400 --out outputs/failure_modes_target_only.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

LIFTED = 0.02  # m above the resting height: the cube left the table
STUDY_LENGTH = 250  # the study's evaluation episode length


def roll(checkpoint: str, quadrants: list[int], n: int, length: int, batch: int, height: int, width: int) -> list[dict]:
    import numpy as np
    import torch
    from lerobot.envs.factory import make_env_pre_post_processors

    from lerobot_egobridge.evaluation import load_checkpoint, policy_action, protocol_seeds
    from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig
    from lerobot_egobridge.viperx.tasks import CUBE_HALF, TABLE_Z

    cfg = EgoBridgeViperXEnvConfig(quadrants=quadrants, observation_height=height, observation_width=width,
                                   episode_length=length)  # fmt: skip
    policy, policy_cfg, pre, post = load_checkpoint(checkpoint, env_cfg=cfg)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=cfg, policy_cfg=policy_cfg)
    seeds = protocol_seeds(n)
    batch = max(1, min(batch, n))
    vec = cfg.create_envs(n_envs=batch, use_async_envs=False)[cfg.type][0]
    rows = []
    try:
        for first in range(0, n, batch):
            chunk = seeds[first : first + batch]
            padded = chunk + [chunk[-1]] * (batch - len(chunk))
            torch.manual_seed(chunk[0])  # as the study's evaluation seeds each batch
            policy.reset()
            obs, _ = vec.reset(seed=padded)
            envs = [e.unwrapped for e in vec.envs]
            quadrants = [int(e.episode.quadrant) for e in envs]
            last = [e.cube_position() for e in envs]  # the cube after the episode's latest step but its final one
            start = [c.copy() for c in last]
            lift, success_at, done = np.zeros(batch), np.full(batch, -1), np.zeros(batch, dtype=bool)
            for t in range(length):
                action = policy_action(policy, vec, obs, env_pre=env_pre, pre=pre, post=post, env_post=env_post)
                obs, _, terminated, truncated, _ = vec.step(action)
                for i, env in enumerate(envs):
                    if done[i]:
                        continue
                    if terminated[i] or truncated[i]:  # LeRobot's vector env has already reset it (same step)
                        done[i] = True
                        success_at[i] = t + 1 if terminated[i] else -1
                        continue
                    last[i] = env.cube_position()
                    lift[i] = max(lift[i], last[i][2] - TABLE_Z - CUBE_HALF)
            for i in range(len(chunk)):
                cube = last[i]
                rows.append({"seed": chunk[i], "quadrant": quadrants[i],
                             "success_step": int(success_at[i]), "max_lift_cm": 100 * float(lift[i]),
                             "final_height_cm": 100 * float(cube[2] - TABLE_Z - CUBE_HALF),
                             "travel_cm": 100 * float(np.linalg.norm(cube[:2] - start[i][:2]))})  # fmt: skip
    finally:
        vec.close()
    return rows


def outcome(r: dict) -> str:
    if r["success_step"] > 0:
        return "placed"
    if r["max_lift_cm"] <= 100 * LIFTED:
        return "never lifted"
    return "lifted, held up at the end" if r["final_height_cm"] > 100 * LIFTED else "lifted, set down off the pad"


def table(rows: list[dict], length: int) -> str:
    n = len(rows)
    steps = sorted(r["success_step"] for r in rows if r["success_step"] > 0)
    lines = [f"n = {n} episodes of {length} steps; success steps: {steps}",
             f"successes within {STUDY_LENGTH} steps: {sum(s <= STUDY_LENGTH for s in steps)}; after: "
             f"{sum(s > STUDY_LENGTH for s in steps)}", "", "| outcome | episodes | held-up cubes' travel (cm) |",
             "|---|---|---|"]  # fmt: skip
    for kind in ("placed", "lifted, held up at the end", "lifted, set down off the pad", "never lifted"):
        picked = [r for r in rows if outcome(r) == kind]
        travel = ", ".join(f"{r['travel_cm']:.1f}" for r in picked) if kind.startswith("lifted, held") else ""
        lines.append(f"| {kind} | {len(picked)} / {n} | {travel} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True, help="a pretrained_model folder")
    parser.add_argument("--quadrants", default="0,1,2")
    parser.add_argument("--seeds", type=int, default=50, help="the first N protocol seeds")
    parser.add_argument("--episode-length", type=int, default=STUDY_LENGTH)
    parser.add_argument("--batch", type=int, default=10, help="envs stepped together")
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--out", type=Path, default=None, help="write every episode's numbers here (JSON)")
    args = parser.parse_args()
    rows = roll(args.checkpoint, [int(q) for q in args.quadrants.split(",")], args.seeds, args.episode_length,
                args.batch, args.height, args.width)  # fmt: skip
    if args.out is not None:
        args.out.write_text(json.dumps({"checkpoint": args.checkpoint, "episode_length": args.episode_length,
                                        "episodes": rows}, indent=1))  # fmt: skip
    print(table(rows, args.episode_length))


if __name__ == "__main__":
    main()
