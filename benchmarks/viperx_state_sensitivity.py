"""Where a ViperX policy's closed-loop error comes from: its state input or its images.

For each protocol seed, the scene is played twice up to step ``--at``: once by the policy itself
(closed loop, as lerobot-eval runs it) and once by the scripted expert's own actions (replay). The
policy is then asked for a chunk from each observation, and from the two mixes (closed-loop images
with the replay's state, and the other way round). Each chunk is scored against the expert's next
100 actions: the mean xyz error (cm) of the arm on the target's side. If swapping in the replay's
state removes the closed-loop error, the policy is reacting to state drift, not to what it sees.
Writes ``state_sensitivity.json`` and ``state_sensitivity.md`` under ``--out``.

    MUJOCO_GL=osmesa python benchmarks/viperx_state_sensitivity.py \\
        --checkpoint outputs/vcurve/run/train/checkpoints/004000/pretrained_model --seeds 6 --out outputs/sens
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from lerobot_egobridge.evaluation import load_checkpoint, policy_action, policy_batch, protocol_seeds

VARIANTS = ("closed loop", "replay", "closed images + replay state", "replay images + closed state")


def play(env_cfg, seed: int, steps: int, policy, pre, post, env_pre, env_post, expert_actions):
    """The observation after ``steps`` steps, driven by the policy (``expert_actions`` None) or by the expert."""
    vec = env_cfg.create_envs(n_envs=1, use_async_envs=False)[env_cfg.type][0]
    try:
        obs, _ = vec.reset(seed=[seed])
        policy.reset()
        for t in range(steps):
            if expert_actions is None:
                action = policy_action(policy, vec, obs, env_pre=env_pre, pre=pre, post=post, env_post=env_post)
            else:
                action = expert_actions[t][None]
            obs, *_ = vec.step(action)
        return policy_batch(vec, obs, env_pre=env_pre, pre=pre), vec.envs[0].unwrapped.episode.quadrant
    finally:
        vec.close()


def chunk_error_cm(policy, post, batch: dict, reference: np.ndarray, arm: int) -> float:
    policy.reset()
    with torch.inference_mode():
        chunk = post(policy.predict_action_chunk(batch))[0].numpy()
    n = min(len(chunk), len(reference))
    xyz = slice(7 * arm, 7 * arm + 3)
    return float(100 * np.linalg.norm(chunk[:n, xyz] - reference[:n, xyz], axis=1).mean())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True, help="a pretrained_model folder of a ViperX robot policy")
    parser.add_argument("--seeds", type=int, default=6, help="the first N protocol seeds, seen quadrants 0-2")
    parser.add_argument("--at", type=int, default=50, help="step at which the chunks are compared")
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    from lerobot.envs.factory import make_env_pre_post_processors

    from lerobot_egobridge.datasets.atomic import write_json
    from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig
    from lerobot_egobridge.viperx.env import ViperXEnv
    from lerobot_egobridge.viperx.experts import run_expert_episode

    quadrants = [0, 1, 2]
    env_cfg = EgoBridgeViperXEnvConfig(quadrants=quadrants, observation_height=args.height,
                                       observation_width=args.width, episode_length=250)  # fmt: skip
    policy, policy_cfg, pre, post = load_checkpoint(args.checkpoint, env_cfg=env_cfg)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
    rows = []
    for seed in protocol_seeds(args.seeds):
        expert: list[np.ndarray] = []
        env = ViperXEnv(quadrants=tuple(quadrants), observation_height=args.height, observation_width=args.width)
        run_expert_episode(env, seed, on_step=lambda obs, action, info: expert.append(action))
        expert_actions, quadrant = np.array(expert), env.episode.quadrant
        env.close()
        closed, q_closed = play(env_cfg, seed, args.at, policy, pre, post, env_pre, env_post, None)
        replay, q_replay = play(env_cfg, seed, args.at, policy, pre, post, env_pre, env_post, expert_actions)
        if not quadrant == q_closed == q_replay:
            raise RuntimeError(f"seed {seed}: the expert's scene is not the evaluation's (quadrant {quadrant} vs {q_closed})")
        arm = 0 if quadrant in (0, 2) else 1  # the expert picks with the left arm for quadrants 0 and 2
        batches = {
            VARIANTS[0]: closed,
            VARIANTS[1]: replay,
            VARIANTS[2]: {**closed, "observation.state": replay["observation.state"]},
            VARIANTS[3]: {**replay, "observation.state": closed["observation.state"]},
        }
        reference = expert_actions[args.at : args.at + policy_cfg.chunk_size]
        errors = {name: round(chunk_error_cm(policy, post, b, reference, arm), 2) for name, b in batches.items()}
        z_drift = (closed["observation.state"] - replay["observation.state"]).abs()[0]
        rows.append({"seed": seed, "quadrant": quadrant, "errors_cm": errors,
                     "state_z_drift_max": round(float(z_drift.max()), 3), "state_z_drift_argmax": int(z_drift.argmax())})  # fmt: skip
        print(seed, quadrant, errors, f"max |z drift| {float(z_drift.max()):.2f} (dim {int(z_drift.argmax())})",
              file=sys.stderr)  # fmt: skip

    args.out.mkdir(parents=True, exist_ok=True)
    means = {name: round(float(np.mean([r["errors_cm"][name] for r in rows])), 2) for name in VARIANTS}
    write_json(args.out / "state_sensitivity.json", {"checkpoint": args.checkpoint, "at": args.at, "means_cm": means, "rows": rows})
    lines = [f"Chunk xyz error (cm, target arm, mean over the next {policy_cfg.chunk_size} expert actions) at step "
             f"{args.at}, {len(rows)} protocol seeds, quadrants 0-2; checkpoint `{args.checkpoint}`", "",
             "| seed | quadrant | " + " | ".join(VARIANTS) + " | max state \\|z\\| drift (dim) |",
             "|---|---|" + "---|" * len(VARIANTS) + "---|"]  # fmt: skip
    for r in rows:
        cells = " | ".join(f"{r['errors_cm'][name]:.2f}" for name in VARIANTS)
        lines.append(f"| {r['seed']} | {r['quadrant']} | {cells} | {r['state_z_drift_max']:.2f} ({r['state_z_drift_argmax']}) |")
    lines.append("| mean | | " + " | ".join(f"{means[name]:.2f}" for name in VARIANTS) + " | |")
    (args.out / "state_sensitivity.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
