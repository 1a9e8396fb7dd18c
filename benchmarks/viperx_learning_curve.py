"""Success rate of Target Only (robot demos alone) against training steps, on the ViperX quadrant task.

Trains once with stock lerobot-train at a preset, saving a checkpoint every ``--every`` steps, then
evaluates each checkpoint in the robot's seen quadrants 0-2 on the first ``--seeds`` protocol seeds
(success = ``info["is_success"]`` at any step, 95% Wilson intervals). This is what sizes the quadrant
study's ``cpu`` scale. Writes ``curve.json``, ``curve.md`` and ``curve.png`` under ``--out``; a rerun
skips a finished training run and finished evaluations, trains an interrupted run anew, and refuses a folder
made with other arguments (``settings.json``). ``--act-arg`` evaluates the same checkpoints with an acting
setting changed (e.g. ACT's temporal ensembling); its reports and curve files carry the setting in their names.

    MUJOCO_GL=osmesa OMP_NUM_THREADS=1 python benchmarks/viperx_learning_curve.py --data outputs/vcurve/robot \\
        --episodes 60 --out outputs/vcurve/run --steps 3000 --every 1000 --seeds 30
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
SEEN = (0, 1, 2)


def watch(ckpt: Path, env_cfg, n: int, report: Path, act: dict) -> dict:
    """Roll a checkpoint out on the first ``n`` protocol seeds, one episode at a time, and count what the arms
    did: which gripper closed, whether the cube left the table, and whether only the arm on the target
    quadrant's side closed (the expert picks with the left arm for quadrants 0 and 2, the right for 1 and 3)."""
    if report.is_file():
        return json.loads(report.read_text())
    import numpy as np
    from lerobot.envs.factory import make_env_pre_post_processors

    from lerobot_egobridge.datasets.atomic import write_json
    from lerobot_egobridge.evaluation import load_checkpoint, policy_action, protocol_seeds

    policy, policy_cfg, pre, post = load_checkpoint(str(ckpt), env_cfg=env_cfg, policy_overrides=act)
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
    vec = env_cfg.create_envs(n_envs=1, use_async_envs=False)[env_cfg.type][0]
    episodes = []
    try:
        for seed in protocol_seeds(n):
            obs, _ = vec.reset(seed=[seed])
            policy.reset()
            env = vec.envs[0].unwrapped
            quadrant, rest_z = env.episode.quadrant, float(env.data.qpos[env._cube_qpos + 2])
            grippers, lift = [], 0.0
            for _ in range(env_cfg.episode_length):
                action = policy_action(policy, vec, obs, env_pre=env_pre, pre=pre, post=post, env_post=env_post)
                grippers.append(action[0, [6, 13]])  # per arm [xyz, roll, pitch, yaw, gripper], left first
                obs, _, terminated, truncated, _ = vec.step(action)
                lift = max(lift, float(env.data.qpos[env._cube_qpos + 2]) - rest_z)
                if terminated[0] or truncated[0]:
                    break
            closed = (np.array(grippers) < 0.5).any(axis=0)
            episodes.append({"seed": seed, "quadrant": quadrant, "left_closed": bool(closed[0]),
                             "right_closed": bool(closed[1]), "max_lift_cm": round(100 * lift, 1)})  # fmt: skip
    finally:
        vec.close()
    side = {0: ("left", "right"), 2: ("left", "right"), 1: ("right", "left"), 3: ("right", "left")}
    summary = {
        "n": len(episodes),
        "left_closed": sum(e["left_closed"] for e in episodes),
        "right_closed": sum(e["right_closed"] for e in episodes),
        "lifted": sum(e["max_lift_cm"] > 2 for e in episodes),
        "side_arm_only": sum(e[f"{side[e['quadrant']][0]}_closed"] and not e[f"{side[e['quadrant']][1]}_closed"]
                             for e in episodes),
        "episodes": episodes,
    }
    write_json(report, summary)
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="collect-viperx robot demos to create or reuse")
    parser.add_argument("--episodes", type=int, default=60, help="robot demos (quadrants 0-2) when --data is created")
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--preset", default="egobridge_viperx_cpu")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--every", type=int, default=1000)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--seeds", type=int, default=30)
    parser.add_argument("--episode-length", type=int, default=250)
    parser.add_argument("--watch", type=int, default=0,
                        help="also roll out this many episodes per checkpoint and record what the arms did (watch_*.json)")
    parser.add_argument("--train-arg", action="append", default=[],
                        help="an extra lerobot-train argument, e.g. --train-arg=--policy.chunk_size=16 (repeatable)")
    parser.add_argument("--act-arg", action="append", default=[],
                        help="evaluate the checkpoints with this policy field changed, FIELD=JSON, e.g. "
                             "--act-arg=n_action_steps=1 --act-arg=temporal_ensemble_coeff=0.01 (repeatable; "
                             "reports and curve files get a suffix, so one training serves several)")
    args = parser.parse_args()
    from policy_fields import parse_policy_fields  # benchmarks/ is on sys.path when a script of it runs

    try:
        act = parse_policy_fields(args.act_arg, "--act-arg")
    except ValueError as err:
        sys.exit(str(err))
    tag = "".join(f"__{k}={v}" for k, v in act.items())
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.data.exists():
        subprocess.run([str(BIN / "lerobot-egobridge"), "collect-viperx", "--task", "quadrants", "--embodiment", "robot",
                        "--quadrants", ",".join(map(str, SEEN)), "--episodes", str(args.episodes), "--out", str(args.data),
                        "--repo-id", "local/viperx_robot", "--height", str(args.height), "--width", str(args.width)],
                       check=True, env=env)  # fmt: skip

    from lerobot_egobridge.cotrain.study_folder import pin_settings, train_once
    from lerobot_egobridge.datasets.atomic import write_json
    from lerobot_egobridge.errors import EgoBridgeError
    from lerobot_egobridge.presets import preset_path

    settings = {k: v for k, v in vars(args).items() if k not in ("out", "episodes", "watch", "act_arg")}
    run_dir = args.out / "train"
    cmd = [str(BIN / "lerobot-train"), f"--config_path={preset_path(args.preset)}", "--dataset.repo_id=local/viperx_robot",
           f"--dataset.root={args.data}", "--policy.alignment=none", f"--steps={args.steps}", f"--save_freq={args.every}",
           f"--batch_size={args.batch_size}", f"--log_freq={max(1, args.every // 4)}", f"--output_dir={run_dir}",
           *args.train_arg]  # fmt: skip
    try:
        pin_settings(args.out, {k: str(v) if isinstance(v, Path) else v for k, v in settings.items()})
        train_once(cmd, run_dir, args.out / "train.log", args.out / "train_time.json", [], args.steps)
    except EgoBridgeError as err:
        sys.exit(str(err))

    from lerobot_egobridge.evaluation import evaluate_policy, protocol_seeds, wilson_interval
    from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig

    seeds = protocol_seeds(args.seeds)
    env_cfg = EgoBridgeViperXEnvConfig(quadrants=list(SEEN), observation_height=args.height,
                                       observation_width=args.width, episode_length=args.episode_length)  # fmt: skip
    curve = []
    for step in range(args.every, args.steps + 1, args.every):
        report = args.out / f"eval_{step:06d}{tag}.json"
        if not report.is_file():
            ckpt = run_dir / "checkpoints" / f"{step:06d}" / "pretrained_model"
            result = evaluate_policy(str(ckpt), env_cfg, seeds, policy_overrides=act)
            wins = int(sum(result.successes_95))
            write_json(report, {"success_rate": wins / len(seeds), "successes": wins, "n": len(seeds),
                                "success_rate_ci": wilson_interval(wins, len(seeds))})  # fmt: skip
        row = {"step": step, **json.loads(report.read_text())}
        if args.watch:
            row["watch"] = watch(run_dir / "checkpoints" / f"{step:06d}" / "pretrained_model", env_cfg, args.watch,
                                 args.out / f"watch_{step:06d}{tag}.json", act)  # fmt: skip
        curve.append(row)
    result = {"preset": args.preset, "train_args": args.train_arg, "act_args": act, "data": str(args.data), "batch_size": args.batch_size,
              "seeds": args.seeds, "quadrants": list(SEEN),
              "training": json.loads((args.out / "train_time.json").read_text()),
              "curve": curve}  # fmt: skip
    write_json(args.out / f"curve{tag}.json", result)
    if args.watch:
        lines_w = ["", f"What the arms did ({args.watch} episodes per checkpoint): episodes where each gripper closed "
                   "(command < 0.5), where the cube was lifted > 2 cm, and where only the arm on the target quadrant's "
                   "side closed", "", "| step | left closed | right closed | cube lifted | only the side's arm closed |",
                   "|---|---|---|---|---|"]  # fmt: skip
        for row in curve:
            w = row["watch"]
            lines_w.append(f"| {row['step']} | {w['left_closed']} | {w['right_closed']} | {w['lifted']} | "
                           f"{w['side_arm_only']} |")
    lines = [f"Target Only, preset `{args.preset}` {' '.join(args.train_arg)}, acting {act or 'as trained'}, batch {args.batch_size}, seen quadrants 0-2, {args.seeds} protocol "
             "seeds (SR: 95% Wilson)", "", "| step | SR | successes / n |", "|---|---|---|"]  # fmt: skip
    for row in curve:
        lo, hi = row["success_rate_ci"]
        lines.append(f"| {row['step']} | {100 * row['success_rate']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}] | "
                     f"{row['successes']} / {row['n']} |")  # fmt: skip
    if args.watch:
        lines += lines_w
    (args.out / f"curve{tag}.md").write_text("\n".join(lines) + "\n")

    from curve_plot import plot_curve  # benchmarks/ is on sys.path when a script of it runs

    plot_curve(curve, "success_rate", "Target Only, seen quadrants 0-2", "success rate",
               [(0.5, "issue 10's bar (50%)", {"color": "black", "ls": "--", "lw": 0.8})], args.out / f"curve{tag}.png")
    print((args.out / f"curve{tag}.md").read_text())


if __name__ == "__main__":
    main()
