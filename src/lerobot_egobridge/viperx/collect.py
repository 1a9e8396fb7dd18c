"""Scripted ViperX demos (robot or human) as a LeRobotDataset (the ``collect-viperx`` verb).

The feature layout is the one the real-data converters write, so simulated and real
episodes train the same way:

- robot: ``observation.images.{ego,wrist_left,wrist_right}`` (video), ``observation.state``
  (14: per arm 6 joints + gripper, left first), ``action`` (14: per arm [xyz, roll, pitch,
  yaw, gripper] of ee_gripper_link in the ego camera frame), ``action.joints`` (14: the
  joint targets IK produced for that action); 50 fps.
- human: ``observation.images.ego``, ``observation.state`` (6: hand xyz, left then right,
  ego frame), ``action`` (6: commanded hand xyz, ego frame); 50 fps.

Episode ``i`` uses seed ``--seed + i`` (human demos default to seeds of their own, ``HUMAN_SEED_OFFSET``
above the robot's) and, for the quadrant task, target quadrant
``quadrants[i % len(quadrants)]`` (balanced); failed expert episodes are skipped and
retried with the next seed. Only successful episodes are written, into a temp folder
beside ``--out`` that is renamed into place when complete. ``--perturb-std`` (robot only) pushes
the arms off the expert's path while recording (``experts.Perturbation``); the dataset's
``action`` and ``action.joints`` stay the expert's own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_egobridge.datasets.atomic import atomic_dir
from lerobot_egobridge.datasets.writer import create_dataset, finalize, save_episode
from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.viperx.rig import FPS, human_features, robot_features

ATTEMPTS_PER_EPISODE = 3
HUMAN_SEED_OFFSET = 20_000  # default human seeds sit this far above the robot's: no robot scene replayed


def demo_frame(obs: dict, action: np.ndarray, info: dict, embodiment: str, task: str) -> dict:
    """One env step as a LeRobotDataset frame in the layout above."""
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
    perturb_std: float = 0.0,
) -> int:
    """Write ``episodes`` successful expert episodes; returns how many seeds were tried."""
    if task != "quadrants" and tuple(quadrants) != (0, 1, 2, 3):
        raise EgoBridgeError(f"--quadrants: only the quadrants task has quadrants (task is {task})")
    from lerobot_egobridge.viperx.experts import Perturbation, run_expert_episode

    try:  # Perturbation owns the rule for its std
        perturb = Perturbation(std=perturb_std) if perturb_std != 0 else None
    except ValueError:
        raise EgoBridgeError(f"--perturb-std must be a finite number >= 0 (metres), got {perturb_std}") from None
    if perturb is not None and embodiment != "robot":
        raise EgoBridgeError("--perturb-std: only robot demos are perturbed (human demos vary by their own style)")
    from tqdm import tqdm

    from lerobot_egobridge.viperx.env import ViperXEnv

    env = ViperXEnv(
        task=task, embodiment=embodiment, quadrants=quadrants, observation_height=height, observation_width=width
    )
    features = robot_features((height, width)) if embodiment == "robot" else human_features((height, width))
    tried = kept = 0
    try:
        with atomic_dir(out, overwrite=overwrite) as work:
            dataset = create_dataset(repo_id, FPS, features, work / "result", f"viperx_{embodiment}", rendered=True)
            bar = tqdm(total=episodes, desc=f"{task}/{embodiment} demos", unit="ep")
            while kept < episodes:
                if tried >= ATTEMPTS_PER_EPISODE * episodes:
                    raise EgoBridgeError(
                        f"{out}: the {embodiment} expert solved only {kept} of {tried} {task} episodes "
                        f"(seeds from {seed}); {episodes} requested"
                    )
                quadrant = quadrants[kept % len(quadrants)] if task == "quadrants" else None
                frames: list[dict] = []
                ok = run_expert_episode(
                    env,
                    seed + tried,
                    {"quadrant": quadrant} if quadrant is not None else None,
                    on_step=lambda o, a, i: frames.append(demo_frame(o, a, i, embodiment, env.task_description)),
                    perturb=perturb,
                )
                tried += 1
                if ok:
                    for frame in frames:
                        dataset.add_frame(frame)
                    save_episode(dataset)
                    kept += 1
                    bar.update(1)
                bar.set_postfix(tried=tried)
            bar.close()
            finalize(dataset)
    finally:
        env.close()
    return tried
