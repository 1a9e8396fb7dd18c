"""ViperX rig: env steps/s with and without rendering, and scripted-expert success rates.

    .venv/bin/python benchmarks/bench_viperx_env.py [--steps 200] [--seeds 20]

Steps/s are timed on the scripted expert's own actions (so the IK sees realistic targets)
after one warm-up episode; success is measured on seeds 10000.. (the collect-viperx
default), ``--seeds`` per task and embodiment, quadrants cycling 0..3.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "osmesa")

from tqdm import tqdm  # noqa: E402

from lerobot_egobridge.viperx.env import ViperXEnv  # noqa: E402
from lerobot_egobridge.viperx.experts import ViperXExpert, run_expert_episode  # noqa: E402


def steps_per_second(steps: int, **env_kwargs) -> float:
    env = ViperXEnv(**env_kwargs)
    expert = ViperXExpert(env)
    env.reset(seed=0, options={"quadrant": 0})
    expert.reset()
    env.step(expert.act())  # first render creates the GL context
    done, t0 = 0, time.perf_counter()
    while done < steps:
        _, _, terminated, truncated, _ = env.step(expert.act())
        done += 1
        if terminated or truncated:
            env.reset(seed=done, options={"quadrant": done % 4})
            expert.reset()
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def success_rate(task: str, embodiment: str, seeds: int) -> tuple[int, float]:
    env = ViperXEnv(task=task, embodiment=embodiment, obs_type="state")
    wins, t0 = 0, time.perf_counter()
    for k in tqdm(range(seeds), desc=f"{task}/{embodiment}", leave=False):
        options = {"quadrant": k % 4} if task == "quadrants" else None
        wins += run_expert_episode(env, 10000 + k, options)
    return wins, (time.perf_counter() - t0) / seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()

    print(f"MUJOCO_GL={os.environ['MUJOCO_GL']}")
    print("| embodiment | action | observation | steps/s |\n|---|---|---|---|")
    cases = [
        ("robot", "joints", "state", None),
        ("robot", "cartesian", "state", None),
        ("robot", "cartesian", "pixels_agent_pos", (96, 128)),
        ("robot", "cartesian", "pixels_agent_pos", (240, 320)),
        ("robot", "cartesian", "pixels_agent_pos", (480, 640)),
        ("human", "cartesian", "state", None),
        ("human", "cartesian", "pixels_agent_pos", (240, 320)),
        ("human", "cartesian", "pixels_agent_pos", (480, 640)),
    ]
    for embodiment, action_mode, obs_type, size in cases:
        kwargs = dict(embodiment=embodiment, action_mode="cartesian", obs_type=obs_type)
        if size:
            kwargs.update(observation_height=size[0], observation_width=size[1])
        if action_mode == "joints":
            # Replay the expert's IK joint targets in joint mode: same motion, no IK cost.
            rate = joint_mode_rate(args.steps)
        else:
            rate = steps_per_second(args.steps, **kwargs)
        cams = "3 cams" if embodiment == "robot" else "1 cam"
        obs = "state only" if size is None else f"{cams} {size[0]}x{size[1]}"
        print(f"| {embodiment} | {action_mode} | {obs} | {rate:.0f} |")

    print("\n| task | embodiment | expert success | s/episode (no render) |\n|---|---|---|---|")
    for task in ("quadrants", "relay"):
        for embodiment in ("robot", "human"):
            wins, per_ep = success_rate(task, embodiment, args.seeds)
            print(f"| {task} | {embodiment} | {wins}/{args.seeds} | {per_ep:.2f} |")


def joint_mode_rate(steps: int) -> float:
    """Steps/s of the robot in joint mode, replaying joint targets recorded from the expert."""
    recorder = ViperXEnv(obs_type="state")
    targets = []
    run_expert_episode(recorder, 0, {"quadrant": 0}, on_step=lambda o, a, i: targets.append(i["action_joints"]))
    env = ViperXEnv(obs_type="state", action_mode="joints")
    env.reset(seed=0, options={"quadrant": 0})
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, terminated, truncated, _ = env.step(targets[k % len(targets)])
        if terminated or truncated:
            env.reset(seed=k)
    return steps / (time.perf_counter() - t0)


if __name__ == "__main__":
    main()
