"""Co-training on a robot and a human dataset inside stock lerobot-train.

Public API: ``CoTrainingDataset``, ``CoTrainingSampler``, ``load_human_dataset`` (for users with
their own training loops) and ``install_train_hook`` (what importing the plugin does).
"""

from lerobot_egobridge.cotrain.train_hook import install as install_train_hook
from lerobot_egobridge.errors import CoTrainingError


def __getattr__(name: str):
    # The dataset pieces import LeRobotDataset (seconds); only load them when asked for.
    if name in ("CoTrainingDataset", "hold_padded_steps", "load_human_dataset", "resample_chunk"):
        from lerobot_egobridge.cotrain import dataset

        return getattr(dataset, name)
    if name == "CoTrainingSampler":
        from lerobot_egobridge.cotrain.sampler import CoTrainingSampler

        return CoTrainingSampler
    raise AttributeError(name)


__all__ = [
    "CoTrainingDataset",
    "CoTrainingError",
    "CoTrainingSampler",
    "hold_padded_steps",
    "install_train_hook",
    "load_human_dataset",
    "resample_chunk",
]
