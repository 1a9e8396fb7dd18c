"""`lerobot-egobridge collect-viperx`: scripted ViperX demos (robot or human) as a LeRobotDataset.

The feature layout is the one the real-data converters write, so simulated and real
episodes train the same way:

- robot: ``observation.images.{ego,wrist_left,wrist_right}`` (video), ``observation.state``
  (14: per arm 6 joints + gripper, left first), ``action`` (14: per arm [xyz, roll, pitch,
  yaw, gripper] of ee_gripper_link in the ego camera frame), ``action.joints`` (14: the
  joint targets IK produced for that action); 50 fps.
- human: ``observation.images.ego``, ``observation.state`` (6: hand xyz, left then right,
  ego frame), ``action`` (6: commanded hand xyz, ego frame); 50 fps.

Episode ``i`` uses seed ``--seed + i`` and, for the quadrant task, target quadrant
``quadrants[i % len(quadrants)]`` (balanced); failed expert episodes are skipped and
retried with the next seed. Only successful episodes are written, into a temp folder
beside ``--out`` that is renamed into place when complete.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lerobot_egobridge.cli import CliError

FPS = 50
DEFAULT_SEED = 10000  # above the evaluation seed range [101, 9999]
ATTEMPTS_PER_EPISODE = 3
ROBOT_CAMERAS = ("ego", "wrist_left", "wrist_right")
_ARM_NAMES = ("x", "y", "z", "roll", "pitch", "yaw", "gripper")
_JOINT_NAMES = ("waist", "shoulder", "elbow", "forearm_roll", "wrist_angle", "wrist_rotate", "gripper")


def dataset_features(embodiment: str, height: int, width: int) -> dict[str, dict]:
    """LeRobotDataset features for one embodiment (names shared with the converters)."""
    video = {"dtype": "video", "shape": (height, width, 3), "names": ["height", "width", "channels"]}
    if embodiment == "robot":
        joints = [f"{side}_{n}" for side in ("left", "right") for n in _JOINT_NAMES]
        cartesian = [f"{side}_{n}" for side in ("left", "right") for n in _ARM_NAMES]
        return {
            **{f"observation.images.{cam}": dict(video) for cam in ROBOT_CAMERAS},
            "observation.state": {"dtype": "float32", "shape": (14,), "names": joints},
            "action": {"dtype": "float32", "shape": (14,), "names": cartesian},
            "action.joints": {"dtype": "float32", "shape": (14,), "names": joints},
        }
    hands = [f"{side}_{n}" for side in ("left", "right") for n in ("x", "y", "z")]
    return {
        "observation.images.ego": dict(video),
        "observation.state": {"dtype": "float32", "shape": (6,), "names": hands},
        "action": {"dtype": "float32", "shape": (6,), "names": hands},
    }


def _frame(obs: dict, action: np.ndarray, info: dict, embodiment: str, task: str) -> dict:
    frame = {f"observation.images.{cam}": img for cam, img in obs["pixels"].items()}
    frame["observation.state"] = np.asarray(obs["agent_pos"], dtype=np.float32)
    frame["action"] = np.asarray(action, dtype=np.float32)
    if embodiment == "robot":
        frame["action.joints"] = np.asarray(info["action_joints"], dtype=np.float32)
    frame["task"] = task
    return frame


def collect(
    out: Path,
    repo_id: str,
    task: str,
    embodiment: str,
    episodes: int,
    quadrants: tuple[int, ...],
    seed: int,
    height: int,
    width: int,
    overwrite: bool = False,
) -> int:
    """Write ``episodes`` successful expert episodes; returns how many seeds were tried."""
    from tqdm import tqdm

    from lerobot_egobridge.convert.atomic import atomic_dir
    from lerobot_egobridge.convert.lerobot_writer import create_dataset
    from lerobot_egobridge.envs.viperx_env import ViperXEnv
    from lerobot_egobridge.envs.viperx_experts import run_expert_episode

    env = ViperXEnv(
        task=task, embodiment=embodiment, quadrants=quadrants, observation_height=height, observation_width=width
    )
    tried = kept = 0
    try:
        with atomic_dir(out, overwrite=overwrite) as work:
            dataset = create_dataset(
                repo_id, FPS, dataset_features(embodiment, height, width), work / "result", f"viperx_{embodiment}"
            )
            bar = tqdm(total=episodes, desc=f"{task}/{embodiment} demos", unit="ep")
            while kept < episodes:
                if tried >= ATTEMPTS_PER_EPISODE * episodes:
                    raise CliError(
                        f"{out}: the {embodiment} expert solved only {kept} of {tried} {task} episodes "
                        f"(seeds from {seed}); {episodes} requested"
                    )
                quadrant = quadrants[kept % len(quadrants)] if task == "quadrants" else None
                frames: list[dict] = []
                ok = run_expert_episode(
                    env,
                    seed + tried,
                    {"quadrant": quadrant} if quadrant is not None else None,
                    on_step=lambda o, a, i: frames.append(_frame(o, a, i, embodiment, env.task_description)),
                )
                tried += 1
                if ok:
                    for frame in frames:
                        dataset.add_frame(frame)
                    dataset.save_episode()
                    kept += 1
                    bar.update(1)
                bar.set_postfix(tried=tried)
            bar.close()
            dataset.finalize()
    finally:
        env.close()
    return tried


def _quadrant_list(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list like 0,1,2, got {text!r}") from None
    if not values or any(v not in range(4) for v in values):
        raise argparse.ArgumentTypeError(f"quadrants must be in 0..3, got {text!r}")
    return values


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _run(args: argparse.Namespace) -> int:
    if args.task != "quadrants" and args.quadrants != (0, 1, 2, 3):
        raise CliError(f"--quadrants: only the quadrants task has quadrants (task is {args.task})")
    tried = collect(
        Path(args.out),
        args.repo_id,
        args.task,
        args.embodiment,
        args.episodes,
        args.quadrants,
        args.seed,
        args.height,
        args.width,
        args.overwrite,
    )
    print(f"wrote {args.episodes} {args.task}/{args.embodiment} episodes ({tried} seeds tried) to {args.out}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "collect-viperx",
        help="scripted bimanual ViperX demos (robot or human embodiment) as a LeRobotDataset",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("--task", choices=("quadrants", "relay"), default="quadrants")
    parser.add_argument("--embodiment", choices=("robot", "human"), required=True)
    parser.add_argument("--quadrants", type=_quadrant_list, default=(0, 1, 2, 3), help="e.g. 0,1,2 (quadrants task)")
    parser.add_argument("--episodes", type=_positive, required=True)
    parser.add_argument("--out", required=True, help="dataset folder to create")
    parser.add_argument("--repo-id", required=True, help="dataset repo id, e.g. me/viperx_robot")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help="first episode seed")
    parser.add_argument("--height", type=_positive, default=240, help="image height (native 480)")
    parser.add_argument("--width", type=_positive, default=320, help="image width (native 640)")
    parser.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    parser.set_defaults(func=_run)
