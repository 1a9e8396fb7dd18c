"""Push-T expert demos as LeRobotDatasets (the ``collect-pusht`` and ``collect-pusht-mixture`` verbs).

Episodes are rolled out by the scripted expert in worker processes (``datasets.rollouts``; seed
order is kept, so a run is reproducible for a given ``--seed``), only successful ones are kept,
and the main process writes them through the plugin's dataset writer into a
temp dir next to the target, renamed into place only when complete. Seeds start at
``DEMO_SEED``, above the evaluation protocol's [101, 9999], so demos never share an
initial state with the evaluation episodes.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_egobridge.datasets.atomic import atomic_dir
from lerobot_egobridge.datasets.rollouts import Rollout, RolloutPool
from lerobot_egobridge.datasets.writer import new_dataset, save_episode
from lerobot_egobridge.errors import EgoBridgeError

FPS = 10
MAX_STEPS = 300
HUMAN_SEED_OFFSET = 1_000_000  # the human dataset's seed block
ATTEMPTS_PER_EPISODE = 3  # give up after this many tries per requested episode

FEATURES = {
    "observation.image": {"dtype": "video", "shape": (96, 96, 3), "names": ["height", "width", "channels"]},
    "observation.state": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
    "action": {"dtype": "float32", "shape": (2,), "names": ["x", "y"]},
}

# Paper appendix "Sim PushT": (pusher, background, t_shape, episodes).
ROBOT_MIXTURE = (("triangle", "white", "original", 100),)
HUMAN_MIXTURE = (
    ("circle", "white", "original", 100),
    ("circle", "purple", "original", 50),
    ("circle", "purple", "mirrored", 50),
    ("circle", "white", "mirrored", 50),
)


@dataclass(frozen=True)
class Variant:
    pusher: str
    background: str
    t_shape: str

    @property
    def task(self) -> str:
        """Task string of the episodes (the env's ``task_description`` too)."""
        return f"{self.pusher}/{self.background}/{self.t_shape}"


def rollout_expert(job: tuple[Variant, int]) -> tuple[int, bool, np.ndarray, np.ndarray, np.ndarray]:
    """One expert episode: (seed, success, images (T,96,96,3), states (T,2), actions (T,2))."""
    from lerobot_egobridge.pusht.env import EgoBridgePushTEnv
    from lerobot_egobridge.pusht.expert import PushTExpert

    variant, seed = job
    env = EgoBridgePushTEnv(
        pusher=variant.pusher, background=variant.background, t_shape=variant.t_shape, obs_type="pixels_agent_pos"
    )
    expert = PushTExpert(env)
    obs, _ = env.reset(seed=seed)
    images, states, actions = [], [], []
    success = False
    for _ in range(MAX_STEPS):
        action = expert.act()
        images.append(obs["pixels"])
        states.append(obs["agent_pos"])
        actions.append(action)
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            success = bool(info["is_success"])
            break
    env.close()
    return (
        seed,
        success,
        np.stack(images).astype(np.uint8),
        np.asarray(states, dtype=np.float32),
        np.asarray(actions, dtype=np.float32),
    )


def _collect_into(dataset, variant: Variant, episodes: int, seed: int, pool) -> int:
    """Add ``episodes`` successful expert episodes of ``variant`` to ``dataset``; returns seeds tried."""
    from tqdm import tqdm

    jobs = [(variant, s) for s in range(seed, seed + ATTEMPTS_PER_EPISODE * episodes)]
    kept = tried = 0
    bar = tqdm(total=episodes, desc=f"{variant.task} demos")
    for _, success, images, states, actions in pool.ordered(jobs):
        tried += 1
        if success:
            for img, st, act in zip(images, states, actions, strict=True):
                dataset.add_frame({"observation.image": img, "observation.state": st, "action": act, "task": variant.task})
            save_episode(dataset)
            kept += 1
            bar.update(1)
        bar.set_postfix(tried=tried)
        if kept == episodes:
            break
    bar.close()
    if kept < episodes:
        raise EgoBridgeError(
            f"{variant.task}: the expert solved only {kept} of {tried} seeds from {seed}, {episodes} episodes requested"
        )
    return tried


def _expert_rollouts() -> Rollout:
    """The pool's rollout: each Push-T episode builds its own env, as the variant changes between jobs."""
    return rollout_expert


def rollout_pool(workers: int, name: str) -> RolloutPool:
    """Expert episodes in ``workers`` spawned processes (one: in this process), results in job order."""
    return RolloutPool(workers, _expert_rollouts, name)


def write_into(root: Path, repo_id: str, parts: list[tuple[Variant, int]], seed: int, pool: RolloutPool) -> None:
    """Write one LeRobotDataset at ``root`` holding ``parts`` (variant, episodes) in order."""
    with new_dataset(repo_id, FPS, FEATURES, root, "pusht_" + parts[0][0].pusher, rendered=True) as dataset:
        next_seed = seed
        for variant, episodes in parts:
            next_seed += _collect_into(dataset, variant, episodes, next_seed, pool)


def write_dataset(
    out: Path, repo_id: str, parts: list[tuple[Variant, int]], seed: int, workers: int = 1, overwrite: bool = False
) -> None:
    """:func:`write_into` a folder that appears at ``out`` only when complete."""
    with atomic_dir(Path(out), overwrite) as work, rollout_pool(workers, str(out)) as pool:
        write_into(work / "result", repo_id, parts, seed, pool)


def scaled(parts, scale: float) -> list[tuple[Variant, int]]:
    """The paper's mixture table with every episode count multiplied by ``scale`` (at least 1)."""
    if scale <= 0:
        raise EgoBridgeError(f"--scale: must be > 0, got {scale}")
    return [(Variant(p, b, t), max(1, round(n * scale))) for p, b, t, n in parts]


def write_mixture(
    out: Path, repo_prefix: str, scale: float, seed: int, workers: int, overwrite: bool = False
) -> tuple[int, int]:
    """The paper's Push-T data at ``scale``: ``out/robot`` and ``out/human`` (disjoint seed blocks),
    appearing together when both are complete; returns their episode counts."""
    robot, human = scaled(ROBOT_MIXTURE, scale), scaled(HUMAN_MIXTURE, scale)
    with atomic_dir(Path(out), overwrite) as work, rollout_pool(workers, str(out)) as pool:
        write_into(work / "result" / "robot", f"{repo_prefix}_robot", robot, seed, pool)
        write_into(work / "result" / "human", f"{repo_prefix}_human", human, seed + HUMAN_SEED_OFFSET, pool)
    return sum(n for _, n in robot), sum(n for _, n in human)
