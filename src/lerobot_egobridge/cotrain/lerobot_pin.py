"""The one LeRobot release whose private internals the co-training code reproduces.

The train hook swaps three names inside ``lerobot_train`` and the episode reader repeats
``DatasetReader.get_item``'s recipe. Co-training refuses any other version and the reader falls
back to reading item by item; it is also the ``lerobot==`` pin in pyproject.toml.
"""

SUPPORTED_LEROBOT = "0.6.1"
