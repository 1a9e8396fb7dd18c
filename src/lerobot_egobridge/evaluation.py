"""Evaluation: loading a LeRobot checkpoint, rolling it out on chosen seeds, and the paper's
protocol (appendix "Supplementary Simulation Results").

Seeds: ``np.random.default_rng(42).choice(np.arange(101, 10000), size=100, replace=False)``,
i.e. 100 distinct seeds in [101, 9999] in draw order. Per episode we keep the max of
gym-pusht's reward ``clip(coverage / 0.95, 0, 1)`` over the steps up to the first done.
Mean Reward = mean of those maxima; SR = share of episodes whose max reward > 0.9;
``success_95`` is gym-pusht's own success (coverage > 0.95 at some step), which
``lerobot-eval`` reports as ``pc_success``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

SEED_LOW = 101
SEED_HIGH = 9999
N_SEEDS = 100
GENERATOR_SEED = 42
SR_REWARD = 0.9
DEMO_SEED = 10000
"""First seed of scripted demos (every collector): above [101, 9999], so a demo never starts
from an evaluation episode's initial state."""


def protocol_seeds(n: int = N_SEEDS, generator_seed: int = GENERATOR_SEED) -> list[int]:
    """The protocol's episode seeds: ``n`` distinct integers in [101, 9999], drawn without replacement."""
    if not 1 <= n <= SEED_HIGH - SEED_LOW + 1:
        raise ValueError(f"n must be in [1, {SEED_HIGH - SEED_LOW + 1}], got {n}")
    rng = np.random.default_rng(generator_seed)
    return [int(s) for s in rng.choice(np.arange(SEED_LOW, SEED_HIGH + 1), size=n, replace=False)]


def bootstrap_ci(values: Sequence[float], level: float = 0.95, n_resamples: int = 10_000, seed: int = 0) -> list[float]:
    """Percentile bootstrap interval of the mean over episodes (seeds resampled with replacement)."""
    v = np.asarray(values, dtype=np.float64)
    means = np.random.default_rng(seed).choice(v, size=(n_resamples, len(v)), replace=True).mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return [float(lo), float(hi)]


def wilson_interval(successes: int, n: int, level: float = 0.95) -> list[float]:
    """Wilson score interval of a success rate: sensible at 0/n and n/n, where the normal one is not."""
    from scipy.stats import norm

    z = float(norm.ppf((1 + level) / 2))
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    # At 0/n and n/n the bound is exactly 0 or 1; rounding would leave e.g. 7e-18 in a report.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return [float(lo), float(hi)]


@dataclass
class ProtocolResult:
    """Per-episode outcomes and the paper's summary numbers."""

    seeds: list[int]
    max_rewards: list[float]
    successes_95: list[bool]
    steps: list[int] = field(default_factory=list)

    @property
    def mean_reward(self) -> float:
        return float(np.mean(self.max_rewards))

    @property
    def success_rate(self) -> float:
        """The paper's SR: share of episodes whose max reward exceeds 0.9."""
        return float(np.mean(np.asarray(self.max_rewards) > SR_REWARD))

    @property
    def success_95(self) -> float:
        return float(np.mean(self.successes_95))

    def summary(self) -> dict:
        """The paper's numbers with 95% intervals over the episodes (seeds): bootstrap for the Mean
        Reward, Wilson for the success rate."""
        return {
            "n_episodes": len(self.seeds),
            "mean_reward": self.mean_reward,
            "mean_reward_ci": bootstrap_ci(self.max_rewards),
            "success_rate": self.success_rate,
            # Wilson, not the bootstrap: a bootstrap of 0/n is [0, 0], which no one should read as certainty.
            "success_rate_ci": wilson_interval(int(np.sum(np.asarray(self.max_rewards) > SR_REWARD)), len(self.seeds)),
            "success_95": self.success_95,
        }

    def to_dict(self) -> dict:
        return {**self.summary(), "episodes": asdict(self)}


def load_checkpoint(
    policy_path: str, device: str = "cpu", *, env_cfg=None, ds_meta=None, policy_overrides: dict | None = None
):
    """A LeRobot checkpoint as lerobot-eval builds it: (policy in eval mode, its config, pre-, post-processor).

    Features come from ``env_cfg`` (rollouts) or ``ds_meta`` (offline scoring on a dataset).
    ``policy_overrides`` sets config fields before the policy is built, as ``--policy.<field>=`` does
    for lerobot-eval (acting settings such as ``n_action_steps``), and checks them as the config does
    (values are taken as given: no string parsing, unlike draccus).
    """
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    policy_cfg = PreTrainedConfig.from_pretrained(policy_path)
    if policy_overrides:
        policy_cfg = replace(policy_cfg, **policy_overrides)
    policy_cfg.pretrained_path = policy_path
    policy_cfg.device = device
    policy = make_policy(cfg=policy_cfg, env_cfg=env_cfg, ds_meta=ds_meta)
    policy.eval()
    preprocessor, postprocessor = make_pre_post_processors(
        policy_cfg=policy_cfg,
        pretrained_path=policy_path,
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    return policy, policy_cfg, preprocessor, postprocessor


def policy_batch(vec, obs: dict, *, env_pre, pre) -> dict:
    """A vector env's observation as the policy takes it: LeRobot's observation conversion, each env's
    task string, the env's and the policy's preprocessors (as lerobot-eval's rollout prepares each step)."""
    from lerobot.envs.utils import preprocess_observation

    batch = preprocess_observation(obs)
    batch["task"] = list(vec.call("task_description"))
    return pre(env_pre(batch))


def policy_action(policy, vec, obs: dict, *, env_pre, pre, post, env_post) -> np.ndarray:
    """The action ``policy`` takes on ``obs``, as an array ``vec.step`` accepts: for scripts that step an
    env themselves to look inside it (the study's rollouts use lerobot-eval's ``rollout``)."""
    import torch

    with torch.inference_mode():
        chosen = policy.select_action(policy_batch(vec, obs, env_pre=env_pre, pre=pre))
        action = env_post({"action": post(chosen)})["action"]
    return action.cpu().numpy() if torch.is_tensor(action) else np.asarray(action)


def evaluate_policy(
    policy_path: str,
    env_cfg,
    seeds: Sequence[int],
    batch_size: int = 10,
    device: str = "cpu",
    policy_overrides: dict | None = None,
) -> ProtocolResult:
    """Evaluate a LeRobot checkpoint on the protocol seeds with lerobot-eval's own rollout
    (``policy_overrides``: as for ``load_checkpoint``)."""
    import torch
    from lerobot.envs.factory import make_env_pre_post_processors
    from lerobot.scripts.lerobot_eval import rollout
    from tqdm import tqdm

    policy, policy_cfg, preprocessor, postprocessor = load_checkpoint(
        policy_path, device, env_cfg=env_cfg, policy_overrides=policy_overrides
    )
    env_pre, env_post = make_env_pre_post_processors(env_cfg=env_cfg, policy_cfg=policy_cfg)
    seeds = [int(s) for s in seeds]
    batch_size = max(1, min(batch_size, len(seeds)))
    vec = env_cfg.create_envs(n_envs=batch_size, use_async_envs=False)[env_cfg.type][0]
    rewards: list[float] = []
    successes: list[bool] = []
    steps: list[int] = []
    try:
        for start in tqdm(range(0, len(seeds), batch_size), desc="batches"):
            batch = seeds[start : start + batch_size]
            padded = batch + [batch[-1]] * (batch_size - len(batch))
            torch.manual_seed(batch[0])  # the sampler's noise: a cell's numbers never depend on what ran before it
            with torch.no_grad():
                data = rollout(vec, policy, env_pre, env_post, preprocessor, postprocessor, seeds=padded)
            n_steps = data["done"].shape[1]
            done_at = torch.argmax(data["done"].to(int), dim=1)
            done_at = torch.where(data["done"].any(dim=1), done_at, torch.full_like(done_at, n_steps - 1))
            mask = torch.arange(n_steps)[None, :] <= done_at[:, None]
            max_r = (data["reward"] * mask).max(dim=1).values
            succ = (data["success"] & mask).any(dim=1)
            rewards.extend(max_r[: len(batch)].tolist())
            successes.extend(succ[: len(batch)].tolist())
            steps.extend((done_at[: len(batch)] + 1).tolist())
    finally:
        vec.close()
    return ProtocolResult(seeds, rewards, successes, steps)
