"""`lerobot-egobridge collect-pusht` / `collect-pusht-mixture`: expert demos as LeRobotDatasets.

Episodes are rolled out by the scripted expert in worker processes (seed order is
kept, so a run is reproducible for a given ``--seed``), only successful ones are kept,
and the main process writes them with LeRobot's own ``LeRobotDataset`` writer into a
temp dir next to the target, renamed into place only when complete. Default seeds
start at 10000, above the evaluation protocol's [101, 9999], so demos never share an
initial state with the evaluation episodes.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing as mp
import os
import shutil
import tempfile
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_egobridge.cli import CliError

FPS = 10
MAX_STEPS = 300
DEFAULT_SEED = 10000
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
    from lerobot_egobridge.envs.pusht import EgoBridgePushTEnv
    from lerobot_egobridge.envs.pusht_expert import PushTExpert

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
            dataset.save_episode()
            kept += 1
            bar.update(1)
        bar.set_postfix(tried=tried)
        if kept == episodes:
            break
    bar.close()
    if kept < episodes:
        raise CliError(
            f"{variant.task}: the expert solved only {kept} of {tried} seeds from {seed}, {episodes} episodes requested"
        )
    return tried


class RolloutPool:
    """Expert rollouts in ``workers`` spawned processes, results in job order.

    At most ``2 * workers`` jobs are in flight, so stopping early (enough successes)
    wastes little work; ``workers=1`` runs inline, with no process start-up.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = mp.get_context("spawn").Pool(workers) if workers > 1 else None

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, *exc) -> None:
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()

    def ordered(self, jobs: list[tuple[Variant, int]]):
        if self._pool is None:
            yield from map(rollout_expert, jobs)
            return
        pending: deque = deque()
        todo = iter(jobs)
        for job in itertools.islice(todo, 2 * self.workers):
            pending.append(self._pool.apply_async(rollout_expert, (job,)))
        while pending:
            result = pending.popleft().get()
            nxt = next(todo, None)
            if nxt is not None:
                pending.append(self._pool.apply_async(rollout_expert, (nxt,)))
            yield result


def write_dataset(out: Path, repo_id: str, parts: list[tuple[Variant, int]], seed: int, pool: RolloutPool) -> None:
    """Write one LeRobotDataset at ``out`` holding ``parts`` (variant, episodes) in order, atomically."""
    from lerobot.configs import RGBEncoderConfig
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = Path(out)
    if out.exists():
        raise CliError(f"{out}: already exists; choose a new --out directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        root = tmp / "dataset"
        dataset = LeRobotDataset.create(
            repo_id=repo_id,
            fps=FPS,
            features=FEATURES,
            root=root,
            robot_type="pusht_" + parts[0][0].pusher,
            use_videos=True,
            rgb_encoder=RGBEncoderConfig(vcodec="h264"),
        )
        next_seed = seed
        for variant, episodes in parts:
            next_seed += _collect_into(dataset, variant, episodes, next_seed, pool)
        dataset.finalize()
        images = root / "images"  # LeRobot's PNG staging area, empty once the videos are encoded
        if images.is_dir() and not any(p.is_file() for p in images.rglob("*")):
            shutil.rmtree(images)
        root.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _run_collect(args: argparse.Namespace) -> int:
    variant = Variant(args.pusher, args.background, args.t_shape)
    with RolloutPool(args.workers) as pool:
        write_dataset(Path(args.out), args.repo_id, [(variant, args.episodes)], args.seed, pool)
    print(f"wrote {args.episodes} {variant.task} episodes to {args.out}")
    return 0


def _scaled(parts, scale: float) -> list[tuple[Variant, int]]:
    return [(Variant(p, b, t), max(1, round(n * scale))) for p, b, t, n in parts]


def _run_mixture(args: argparse.Namespace) -> int:
    if args.scale <= 0:
        raise CliError(f"--scale: must be > 0, got {args.scale}")
    out = Path(args.out)
    if out.exists():
        raise CliError(f"{out}: already exists; choose a new --out directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        stage = tmp / "mixture"
        stage.mkdir()
        robot = _scaled(ROBOT_MIXTURE, args.scale)
        human = _scaled(HUMAN_MIXTURE, args.scale)
        # Disjoint seed blocks for the two datasets.
        with RolloutPool(args.workers) as pool:
            write_dataset(stage / "robot", f"{args.repo_prefix}_robot", robot, args.seed, pool)
            write_dataset(stage / "human", f"{args.repo_prefix}_human", human, args.seed + 1_000_000, pool)
        stage.rename(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"wrote {out}/robot ({sum(n for _, n in robot)} episodes) and {out}/human ({sum(n for _, n in human)} episodes)")
    return 0


def add_parser(subparsers) -> None:
    """Register ``collect-pusht`` and ``collect-pusht-mixture``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--workers", type=_positive, default=min(4, os.cpu_count() or 1), help="parallel rollout processes")
    common.add_argument("--seed", type=int, default=DEFAULT_SEED, help="first env seed (protocol eval seeds are 101..9999)")

    p = subparsers.add_parser("collect-pusht", parents=[common], help="expert Push-T demos of one variant as a LeRobotDataset")
    p.add_argument("--pusher", choices=("circle", "triangle"), required=True)
    p.add_argument("--background", choices=("white", "purple"), default="white")
    p.add_argument("--t-shape", choices=("original", "mirrored"), default="original")
    p.add_argument("--episodes", type=_positive, required=True, help="successful episodes to keep")
    p.add_argument("--out", required=True, help="dataset root to create (must not exist)")
    p.add_argument("--repo-id", required=True)
    p.set_defaults(func=_run_collect)

    m = subparsers.add_parser(
        "collect-pusht-mixture", parents=[common], help="the paper's Push-T data: robot (triangle) and human (circle, 4 variants)"
    )
    m.add_argument("--out", required=True, help="directory to create; gets robot/ and human/ datasets")
    m.add_argument("--scale", type=float, default=1.0, help="multiply every episode count (paper: 1.0 = 100 robot, 250 human)")
    m.add_argument("--repo-prefix", default="egobridge/pusht", help="repo ids are <prefix>_robot and <prefix>_human")
    m.set_defaults(func=_run_mixture)
