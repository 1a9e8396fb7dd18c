"""The one LeRobot release whose private internals the co-training code reproduces.

The train hook swaps two names inside ``lerobot_train`` and the episode reader repeats
``DatasetReader.get_item``'s recipe; both are checked against this version, which is also
the ``lerobot==`` pin in pyproject.toml.
"""

SUPPORTED_LEROBOT = "0.6.1"
