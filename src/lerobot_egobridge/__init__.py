"""EgoBridge for LeRobot.

Importing this package (LeRobot does it through the ``lerobot_policy_egobridge``
plugin module) registers the ``egobridge`` policy config, the plugin's env configs and
gymnasium ids, and the co-training hook into ``lerobot-train``. Only light config
modules are imported here: every LeRobot CLI imports plugins at start-up.
"""

__version__ = "0.1.0"
