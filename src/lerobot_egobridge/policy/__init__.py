"""The egobridge policy: config, network, processors (LeRobot's file-name convention)."""

from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig

__all__ = ["EgoBridgeConfig"]
