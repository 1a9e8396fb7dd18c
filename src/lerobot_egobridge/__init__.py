"""EgoBridge for LeRobot.

Importing this package (LeRobot does it through the ``lerobot_policy_egobridge`` plugin module)
registers the ``egobridge`` policy config, the plugin's env configs (``egobridge_pusht``,
``egobridge_viperx``) and their gymnasium ids, and the co-training hook into ``lerobot-train``.
It also turns LeRobot's video-decoder fallback traceback into one line. Only light config modules
are imported here: every LeRobot CLI imports plugins at start-up.
"""

from lerobot_egobridge import video_backend
from lerobot_egobridge.cotrain.train_hook import install as _install_train_hook
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig
from lerobot_egobridge.pusht.config import EgoBridgePushtEnvConfig
from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig

__version__ = "0.1.0"
__all__ = ["EgoBridgeConfig", "EgoBridgePushtEnvConfig", "EgoBridgeViperXEnvConfig"]

_install_train_hook()
video_backend.install()
