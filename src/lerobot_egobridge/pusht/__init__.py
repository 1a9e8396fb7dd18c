"""Push-T with circle ("human") and triangle ("robot") pushers on gym-pusht's physics: the env and
its LeRobot config, the scripted expert, demo collection and the paper's evaluation protocol.

The env loads pymunk and pygame; import it from ``lerobot_egobridge.pusht.env``.
"""

from lerobot_egobridge.pusht.config import GYM_ID, EgoBridgePushtEnvConfig

__all__ = ["GYM_ID", "EgoBridgePushtEnvConfig"]
