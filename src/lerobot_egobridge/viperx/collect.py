"""Scripted ViperX demos (robot or human) as a LeRobotDataset (the ``collect-viperx`` verb).

The feature layout is the one the real-data converters write, so simulated and real
episodes train the same way:

- robot: ``observation.images.{ego,wrist_left,wrist_right}`` (video), ``observation.state``
  (14: per arm 6 joints + gripper, left first), ``action`` (14: per arm [xyz, roll, pitch,
  yaw, gripper] of ee_gripper_link in the ego camera frame), ``action.joints`` (14: the
  joint targets IK produced for that action); 50 fps.
- human: ``observation.images.ego``, ``observation.state`` (6: hand xyz, left then right,
  ego frame), ``action`` (6: commanded hand xyz, ego frame); 50 fps.

Try ``t`` uses seed ``--seed + t`` (human demos default to seeds of their own, ``HUMAN_SEED_OFFSET``
above the robot's) and, for the quadrant task, the quadrant ``quadrants[k % len(quadrants)]`` where ``k``
episodes are kept so far (balanced); a failed expert episode is skipped and the next seed tried for the
same quadrant. Only successful episodes are written, into a temp folder beside ``--out`` that is renamed
into place when complete. ``--workers N`` rolls the expert out in N spawned processes and writes the same
episodes in the same order as one process does.
``--perturb-std`` (robot only) pushes the arms off the expert's path while recording
(``experts.Perturbation``); the dataset's ``action`` and ``action.joints`` stay the expert's own.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future
from functools import partial
from pathlib import Path

import numpy as np

from lerobot_egobridge.datasets.atomic import atomic_dir
from lerobot_egobridge.datasets.rollouts import RolloutPool
from lerobot_egobridge.datasets.writer import new_dataset, save_episode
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


def episode_frames(env, seed: int, quadrant: int | None, perturb) -> list[dict] | None:
    """One expert episode's frames, or None when the expert failed the scene."""
    from lerobot_egobridge.viperx.experts import run_expert_episode

    frames: list[dict] = []
    ok = run_expert_episode(
        env,
        seed,
        {"quadrant": quadrant} if quadrant is not None else None,
        on_step=lambda o, a, i: frames.append(demo_frame(o, a, i, env.embodiment, env.task_description)),
        perturb=perturb,
    )
    return frames if ok else None


class _SceneRollouts:
    """The pool's rollout: a ViperX scene built once per process; each job (seed, quadrant, perturbation) is one
    episode."""

    def __init__(self, env_kwargs: dict) -> None:
        from lerobot_egobridge.viperx.env import ViperXEnv

        self.env = ViperXEnv(**env_kwargs)

    def __call__(self, job: tuple) -> list[dict] | None:
        return episode_frames(self.env, *job)

    def close(self) -> None:
        self.env.close()


def rollout_pool(workers: int, env_kwargs: dict, name: str) -> RolloutPool:
    """Expert episodes in ``workers`` spawned processes with a scene each (one: in this process)."""
    return RolloutPool(workers, partial(_SceneRollouts, env_kwargs), name)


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
    workers: int = 1,
) -> int:
    """Write ``episodes`` successful expert episodes; returns how many seeds were tried.

    ``workers + 1`` tries are in flight, each rolled out on the guess that the tries before it succeed (the
    guess fixes its quadrant); a failed try cancels the guesses after it, so seeds, quadrants and order are
    exactly those of one process (whose one worker rolls a try out only when its result is fetched)."""
    if task != "quadrants" and tuple(quadrants) != (0, 1, 2, 3):
        raise EgoBridgeError(f"--quadrants: only the quadrants task has quadrants (task is {task})")
    from lerobot_egobridge.viperx.experts import Perturbation

    try:  # Perturbation owns the rule for its std
        perturb = Perturbation(std=perturb_std) if perturb_std != 0 else None
    except ValueError:
        raise EgoBridgeError(f"--perturb-std must be a finite number >= 0 (metres), got {perturb_std}") from None
    if perturb is not None and embodiment != "robot":
        raise EgoBridgeError("--perturb-std: only robot demos are perturbed (human demos vary by their own style)")
    from tqdm import tqdm

    workers = min(workers, episodes)  # a process more than episodes would only build a scene
    env_kwargs = dict(task=task, embodiment=embodiment, quadrants=quadrants, observation_height=height,
                      observation_width=width)  # fmt: skip
    features = robot_features((height, width)) if embodiment == "robot" else human_features((height, width))
    guessed = task == "quadrants" and len(set(quadrants)) > 1  # else a try's quadrant cannot depend on the others
    limit = ATTEMPTS_PER_EPISODE * episodes
    ahead: deque[Future] = deque()  # tries tried, tried + 1, ...: the guess above
    tried = kept = 0

    def fill(pool: RolloutPool) -> None:
        while len(ahead) < min(workers + 1, episodes - kept) and tried + len(ahead) < limit:
            quadrant = quadrants[(kept + len(ahead)) % len(quadrants)] if task == "quadrants" else None
            ahead.append(pool.submit((seed + tried + len(ahead), quadrant, perturb)))

    with (
        atomic_dir(out, overwrite=overwrite) as work,
        rollout_pool(workers, env_kwargs, str(out)) as pool,
        new_dataset(repo_id, FPS, features, work / "result", f"viperx_{embodiment}", rendered=True) as dataset,
    ):
        bar = tqdm(total=episodes, desc=f"{task}/{embodiment} demos", unit="ep")
        while kept < episodes:
            fill(pool)
            if not ahead:
                raise EgoBridgeError(
                    f"{out}: the {embodiment} expert solved only {kept} of {tried} {task} episodes "
                    f"(seeds from {seed}); {episodes} requested"
                )
            frames = pool.result(ahead.popleft())
            tried += 1
            if frames is None and guessed:
                for later in ahead:  # they guessed this try would succeed: their quadrants are wrong
                    later.cancel()
                ahead.clear()
            elif frames is not None:
                kept += 1
                fill(pool)  # the processes roll out while this episode is encoded
                for frame in frames:
                    dataset.add_frame(frame)
                save_episode(dataset)
                bar.update(1)
            bar.set_postfix(tried=tried)
        bar.close()
    return tried
