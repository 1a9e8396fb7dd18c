"""`--env.type=egobridge_viperx`: the bimanual ViperX rig (robot embodiment) for lerobot-eval.

Light on purpose (every LeRobot CLI imports the plugin at start-up): a dataclass and
gymnasium registrations by entry-point string; mujoco loads only when an env is made.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_egobridge.viperx.rig import CAMERAS, FPS

GYM_NAMESPACE = "lerobot_egobridge"
TASKS = {"ViperXQuadrants-v0": ("quadrants", 300), "ViperXRelay-v0": ("relay", 600)}

for _gym_task, (_task, _steps) in TASKS.items():
    if f"{GYM_NAMESPACE}/{_gym_task}" not in gym.registry:
        gym.register(
            id=f"{GYM_NAMESPACE}/{_gym_task}",
            entry_point="lerobot_egobridge.viperx.env:ViperXEnv",
            max_episode_steps=_steps,
            kwargs={"task": _task},
        )


@EnvConfig.register_subclass("egobridge_viperx")
@dataclass
class EgoBridgeViperXEnvConfig(EnvConfig):
    """Bimanual ViperX 300s, ego + wrist cameras, 14-d cartesian (ego frame) or joint actions."""

    task: str | None = "ViperXQuadrants-v0"
    fps: int = FPS
    episode_length: int | None = None  # None: the task's own length (300 quadrants, 600 relay)
    action_mode: str = "cartesian"
    quadrants: list[int] = field(default_factory=lambda: [0, 1, 2, 3])
    obs_type: str = "pixels_agent_pos"
    render_mode: str = "rgb_array"
    observation_height: int = 480
    observation_width: int = 640
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(14,)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(14,)),
        }
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            **{f"pixels/{cam}": f"{OBS_IMAGES}.{cam}" for cam in CAMERAS},
        }
    )

    def __post_init__(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"env.task must be one of {sorted(TASKS)}, got {self.task!r}")
        if self.obs_type == "pixels_agent_pos":
            for cam in CAMERAS:
                self.features[f"pixels/{cam}"] = PolicyFeature(
                    type=FeatureType.VISUAL, shape=(self.observation_height, self.observation_width, 3)
                )

    @property
    def package_name(self) -> str:
        return GYM_NAMESPACE

    @property
    def gym_kwargs(self) -> dict:
        return {
            "embodiment": "robot",
            "action_mode": self.action_mode,
            "quadrants": tuple(self.quadrants),
            "obs_type": self.obs_type,
            "render_mode": self.render_mode,
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "max_episode_steps": self.episode_length or TASKS[self.task][1],
            "episode_length": self.episode_length,  # the env's own clock too: None is the task's length
        }
