"""Two tiny synthetic datasets with the real embodiments' shapes, for the demo and the tests.

Robot: ego + wrist cameras, 14-d joint-like state, 14-d action = two arms of [xyz, euler, gripper].
Human: ego camera only, 6-d state and action (xyz per hand), a different fps, and the same
underlying reach motion played about twice as fast — the temporal gap DTW is meant to absorb.
Both are written through the plugin's one dataset writer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_egobridge.datasets.writer import new_dataset, save_episode

ROBOT_FPS, HUMAN_FPS = 10, 15


def _reach(t: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """xyz of both hands along a smooth reach from a rest pose to ``goal`` (t in [0, 1])."""
    s = 0.5 - 0.5 * np.cos(np.pi * np.clip(t, 0, 1))
    rest = np.array([0.0, -0.2, 0.4, 0.0, 0.2, 0.4])
    return rest + s[:, None] * (goal - rest)


def _render(xyz: np.ndarray, shape: tuple[int, int], tint: tuple[int, int, int]) -> np.ndarray:
    """A frame with one square per hand at its projected image position."""
    h, w = shape
    image = np.full((len(xyz), h, w, 3), 40, dtype=np.uint8)
    image[..., :] = tint
    for hand in range(2):
        u = np.clip(((xyz[:, 3 * hand] + 0.5) * w).astype(int), 2, w - 3)
        v = np.clip(((xyz[:, 3 * hand + 1] + 0.5) * h).astype(int), 2, h - 3)
        for i in range(len(xyz)):
            image[i, v[i] - 2 : v[i] + 3, u[i] - 2 : u[i] + 3] = (255, 200 * hand, 60)
    return image


def _image_feature(shape: tuple[int, int], use_videos: bool) -> dict:
    return {"dtype": "video" if use_videos else "image", "shape": (*shape, 3), "names": ["height", "width", "channels"]}


def make_robot_dataset(
    root: str | Path,
    repo_id: str = "local/egobridge_synthetic_robot",
    *,
    episodes: int = 3,
    frames: int = 24,
    image_shape: tuple[int, int] = (32, 40),
    use_videos: bool = True,
    seed: int = 0,
):
    """Bimanual robot: ``observation.images.{ego,wrist_left}``, 14-d state, 14-d cartesian action."""
    rng = np.random.default_rng(seed)
    features = {
        "observation.images.ego": _image_feature(image_shape, use_videos),
        "observation.images.wrist_left": _image_feature(image_shape, use_videos),
        "observation.state": {"dtype": "float32", "shape": (14,), "names": None},
        "action": {"dtype": "float32", "shape": (14,), "names": None},
    }
    with new_dataset(repo_id, ROBOT_FPS, features, Path(root), lossless=not use_videos) as dataset:
        for _ in range(episodes):
            goal = rng.uniform(-0.3, 0.3, size=6) + np.array([0, 0, 0.3, 0, 0, 0.3])
            xyz = _reach(np.linspace(0, 1, frames), goal)
            action = np.zeros((frames, 14), np.float32)
            for arm in range(2):
                action[:, 7 * arm : 7 * arm + 3] = xyz[:, 3 * arm : 3 * arm + 3]
                action[:, 7 * arm + 3 : 7 * arm + 6] = rng.normal(0, 0.05, size=3)
                action[:, 7 * arm + 6] = np.linspace(0, 1, frames) > 0.7
            state = np.roll(action, 1, axis=0) + rng.normal(0, 0.01, size=action.shape).astype(np.float32)
            ego = _render(xyz, image_shape, (40, 40, 60))
            wrist = _render(xyz[:, ::-1].copy(), image_shape, (20, 60, 20))
            for i in range(frames):
                dataset.add_frame(
                    {
                        "observation.images.ego": ego[i],
                        "observation.images.wrist_left": wrist[i],
                        "observation.state": state[i].astype(np.float32),
                        "action": action[i],
                        "task": "reach",
                    }
                )
            save_episode(dataset)
    return dataset


def make_human_dataset(
    root: str | Path,
    repo_id: str = "local/egobridge_synthetic_human",
    *,
    episodes: int = 4,
    frames: int = 18,
    image_shape: tuple[int, int] = (32, 40),
    use_videos: bool = True,
    precomputed_chunks: int | None = None,
    seed: int = 1,
):
    """Human: ``observation.images.ego`` only, 6-d hand-xyz state and action.

    ``precomputed_chunks=S`` stores Aria-style actions instead: an (S, 6) chunk per frame of the
    future hand positions (every 2nd frame) and an ``action_is_pad`` (S,) mask past the episode end.
    """
    rng = np.random.default_rng(seed)
    features = {
        "observation.images.ego": _image_feature(image_shape, use_videos),
        "observation.state": {"dtype": "float32", "shape": (6,), "names": None},
    }
    if precomputed_chunks:
        features["action"] = {"dtype": "float32", "shape": (precomputed_chunks, 6), "names": None}
        features["action_is_pad"] = {"dtype": "bool", "shape": (precomputed_chunks,), "names": None}
    else:
        features["action"] = {"dtype": "float32", "shape": (6,), "names": None}
    with new_dataset(repo_id, HUMAN_FPS, features, Path(root), lossless=not use_videos) as dataset:
        for _ in range(episodes):
            goal = rng.uniform(-0.3, 0.3, size=6) + np.array([0, 0, 0.3, 0, 0, 0.3])
            xyz = _reach(np.linspace(0, 1.6, frames), goal).astype(np.float32)  # twice as fast, then holds
            ego = _render(xyz, image_shape, (60, 40, 40))
            for i in range(frames):
                frame = {
                    "observation.images.ego": ego[i],
                    "observation.state": xyz[i],
                    "task": "reach",
                }
                if precomputed_chunks:
                    idx = i + 2 * (1 + np.arange(precomputed_chunks))
                    frame["action"] = xyz[np.minimum(idx, frames - 1)]
                    frame["action_is_pad"] = idx >= frames
                else:
                    frame["action"] = xyz[i]
                dataset.add_frame(frame)
            save_episode(dataset)
    return dataset
