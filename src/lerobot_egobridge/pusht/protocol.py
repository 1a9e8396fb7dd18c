"""The paper's Push-T protocol applied to a scripted actor or to a LeRobot checkpoint.

The seeds and the summary numbers are :mod:`lerobot_egobridge.evaluation`'s; this module knows
the Push-T env: its variants and the report ``eval-pusht`` writes.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.evaluation import (
    GENERATOR_SEED,
    SEED_HIGH,
    SEED_LOW,
    ProtocolResult,
    evaluate_policy,
    protocol_seeds,
)


class Actor(Protocol):
    """A closed-loop controller that reads the env's state itself (the scripted expert)."""

    def reset(self) -> None: ...

    def act(self) -> np.ndarray: ...


def run_actor_episodes(
    env_kwargs: dict,
    seeds: Sequence[int],
    make_actor: Callable[[object], Actor],
    max_steps: int = 300,
    progress: bool = True,
) -> ProtocolResult:
    """Roll out a state-reading actor (e.g. the scripted expert) on ``EgoBridgePushTEnv`` for each seed.

    ``make_actor(env)`` is called once, on the env it will act in; ``reset()`` is called
    after every env reset and ``act()`` once per step.
    """
    from tqdm import tqdm

    from lerobot_egobridge.pusht.env import EgoBridgePushTEnv

    env = EgoBridgePushTEnv(**{"obs_type": "state", **env_kwargs})
    actor = make_actor(env)
    rewards, successes, steps = [], [], []
    for seed in tqdm(seeds, desc="episodes", disable=not progress):
        env.reset(seed=int(seed))
        actor.reset()
        best, success, t = 0.0, False, 0
        for t in range(1, max_steps + 1):
            _, reward, terminated, _, info = env.step(actor.act())
            best = max(best, float(reward))
            success = success or bool(info["is_success"])
            if terminated:
                break
        rewards.append(best)
        successes.append(success)
        steps.append(t)
    env.close()
    return ProtocolResult(list(map(int, seeds)), rewards, successes, steps)


class HoldStill:
    """The reference every policy must beat: the pusher stays where the episode starts, so the
    reward is only the block's initial overlap with its goal."""

    def __init__(self, env) -> None:
        self.env = env

    def reset(self) -> None:
        self.target = np.array(self.env.agent.position, dtype=np.float64)

    def act(self) -> np.ndarray:
        return self.target


def evaluate_checkpoint(
    policy_path: Path,
    pusher: str,
    background: str,
    t_shape: str,
    *,
    n_seeds: int = 100,
    episode_length: int = 300,
    batch_size: int = 10,
    device: str = "cpu",
    out: Path | None = None,
) -> dict:
    """A checkpoint on the protocol seeds of one Push-T variant; the report is also written to
    ``out`` (JSON, replaced atomically) when given."""
    from lerobot_egobridge.pusht.config import EgoBridgePushtEnvConfig

    if not (policy_path / "config.json").is_file():
        raise EgoBridgeError(f"{policy_path}: no config.json; pass a pretrained_model directory saved by lerobot-train")
    if not 1 <= n_seeds <= SEED_HIGH - SEED_LOW + 1:
        raise EgoBridgeError(f"--n-seeds: must be in [1, {SEED_HIGH - SEED_LOW + 1}], got {n_seeds}")
    env_cfg = EgoBridgePushtEnvConfig(pusher=pusher, background=background, t_shape=t_shape, episode_length=episode_length)
    result = evaluate_policy(str(policy_path), env_cfg, protocol_seeds(n_seeds), batch_size=batch_size, device=device)
    report = {
        "policy_path": str(policy_path),
        "env": {"pusher": pusher, "background": background, "t_shape": t_shape},
        "protocol": f"{n_seeds} seeds from np.random.default_rng({GENERATOR_SEED})"
        f".choice(np.arange({SEED_LOW}, {SEED_HIGH + 1}), replace=False)",
        **result.to_dict(),
    }
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", dir=out.parent)
        with os.fdopen(fd, "w") as f:
            json.dump(report, f, indent=2)
        os.replace(tmp, out)
    return report
