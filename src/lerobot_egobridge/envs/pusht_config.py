"""`--env.type=egobridge_pusht`: the Push-T variants as a LeRobot env config.

Light on purpose (every LeRobot CLI imports the plugin at start-up): a dataclass and a
gymnasium registration by entry-point string; pymunk and pygame load only when an env
is made.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGE, OBS_STATE

GYM_NAMESPACE = "lerobot_egobridge"
GYM_ID = f"{GYM_NAMESPACE}/PushT-v0"
EPISODE_LENGTH = 300

if GYM_ID not in gym.registry:
    gym.register(
        id=GYM_ID,
        entry_point="lerobot_egobridge.envs.pusht:EgoBridgePushTEnv",
        max_episode_steps=EPISODE_LENGTH,
        kwargs={"obs_type": "state"},
    )


@EnvConfig.register_subclass("egobridge_pusht")
@dataclass
class EgoBridgePushtEnv(EnvConfig):
    """Push-T with a circle ("human") or triangle ("robot") pusher, white or purple floor, original or mirrored T."""

    task: str | None = "PushT-v0"
    fps: int = 10
    episode_length: int = EPISODE_LENGTH
    pusher: str = "triangle"
    background: str = "white"
    t_shape: str = "original"
    obs_type: str = "pixels_agent_pos"
    render_mode: str = "rgb_array"
    observation_width: int = 96
    observation_height: int = 96
    visualization_width: int = 384
    visualization_height: int = 384
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(2,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(2,)),
        }
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
            "pixels": OBS_IMAGE,
        }
    )

    def __post_init__(self) -> None:
        if self.obs_type == "pixels_agent_pos":
            self.features["pixels"] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.observation_height, self.observation_width, 3)
            )
        elif self.obs_type == "environment_state_agent_pos":
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(16,))

    @property
    def package_name(self) -> str:
        return GYM_NAMESPACE

    @property
    def gym_kwargs(self) -> dict:
        return {
            "pusher": self.pusher,
            "background": self.background,
            "t_shape": self.t_shape,
            "obs_type": self.obs_type,
            "render_mode": self.render_mode,
            "observation_width": self.observation_width,
            "observation_height": self.observation_height,
            "visualization_width": self.visualization_width,
            "visualization_height": self.visualization_height,
            "max_episode_steps": self.episode_length,
        }
