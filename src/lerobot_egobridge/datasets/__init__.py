"""The only code that creates and writes LeRobotDatasets: one writer (codec, episode saving, closing),
all-or-nothing output folders, parallel part datasets, the simulated collectors' expert-rollout
processes, the hub push, and the tiny synthetic datasets of the tests and the demo. Every collector
and converter writes through here."""

_LAZY = {
    "new_dataset": "writer",
    "save_episode": "writer",
    "atomic_dir": "atomic",
    "convert_to_dataset": "parts",
    "RolloutPool": "rollouts",
    "push_dataset": "hub",
}


def __getattr__(name: str):
    # LeRobotDataset takes seconds to import; load it only when a writer is asked for.
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"lerobot_egobridge.datasets.{_LAZY[name]}"), name)
    raise AttributeError(name)


__all__ = list(_LAZY)
