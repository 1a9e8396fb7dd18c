"""The bimanual ViperX 300s: the rig (names, sizes, kinematics), its MuJoCo scene and gymnasium
env (robot and human embodiments), tasks, scripted experts, demo collection, and the real-robot
recordings (``viperx.recordings``).

The env and the collector load MuJoCo; import them from their modules.
"""

from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig
from lerobot_egobridge.viperx.rig import viperx_fk, viperx_ik

__all__ = ["EgoBridgeViperXEnvConfig", "viperx_fk", "viperx_ik"]
