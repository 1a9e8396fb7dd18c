"""`--env.type=egobridge_pusht`: the Push-T variants as a LeRobot env config.

Light on purpose (every LeRobot CLI imports the plugin at start-up): a dataclass and a
gymnasium registration by entry-point string; pymunk and pygame load only when an env
is made.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
from lerobot.envs.configs import EnvConfig, PushtEnv

GYM_NAMESPACE = "lerobot_egobridge"
GYM_ID = f"{GYM_NAMESPACE}/PushT-v0"
EPISODE_LENGTH = 300  # PushtEnv's episode_length default too

if GYM_ID not in gym.registry:
    gym.register(
        id=GYM_ID,
        entry_point="lerobot_egobridge.pusht.env:EgoBridgePushTEnv",
        max_episode_steps=EPISODE_LENGTH,
        kwargs={"obs_type": "state"},
    )


@EnvConfig.register_subclass("egobridge_pusht")
@dataclass
class EgoBridgePushtEnvConfig(PushtEnv):
    """LeRobot's Push-T config with the paper's variants: a circle ("human") or triangle ("robot")
    pusher, white or purple floor, original or mirrored T, at the paper's 96x96 observations."""

    # Variant.
    pusher: str = "triangle"
    background: str = "white"
    t_shape: str = "original"
    # Observation size (gym-pusht's default is 96x96; LeRobot's PushtEnv asks for 384).
    observation_width: int = 96
    observation_height: int = 96

    @property
    def package_name(self) -> str:
        return GYM_NAMESPACE

    @property
    def gym_kwargs(self) -> dict:
        return {
            **super().gym_kwargs,
            "pusher": self.pusher,
            "background": self.background,
            "t_shape": self.t_shape,
            "observation_width": self.observation_width,
            "observation_height": self.observation_height,
        }
