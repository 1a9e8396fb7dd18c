"""CoTrainingSampler: which human frame joins each robot frame.

The robot order is LeRobot's own ``EpisodeAwareSampler`` (seeded, resumable). The human order is a
seeded permutation of all usable human frames, cycled across human epochs: the k-th robot sample
of the run (counted across robot epochs) meets human position k. So the pairing is a pure function
of (seed, step) — every accelerate rank computes the same stream and ``BatchSamplerShard`` deals
disjoint batches to the ranks — and all human frames are used even when humans outnumber robots.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np


class CoTrainingSampler:
    """Yields ``(robot_idx, human_idx)`` pairs; state, length and epochs follow the robot sampler."""

    def __init__(
        self,
        robot_sampler,
        human_from_indices: Sequence[int],
        human_to_indices: Sequence[int],
        *,
        seed: int = 0,
        human_absolute_to_relative: dict[int, int] | None = None,
    ):
        self.robot = robot_sampler
        frames = np.concatenate(
            [np.arange(a, b, dtype=np.int64) for a, b in zip(human_from_indices, human_to_indices, strict=True)]
        )
        if human_absolute_to_relative is not None:
            frames = np.array([human_absolute_to_relative[int(f)] for f in frames], dtype=np.int64)
        if frames.size == 0:
            raise ValueError("CoTrainingSampler: the human dataset has no frames")
        self.human_frames = frames
        self.seed = seed
        self._perm_epoch: int | None = None
        self._perm: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.robot)

    def state_dict(self) -> dict:
        return self.robot.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.robot.load_state_dict(state)

    def set_epoch(self, epoch: int) -> None:
        self.robot.set_epoch(epoch)

    def human_at(self, position: int) -> int:
        """Human frame index at a global sample position."""
        epoch, offset = divmod(position, self.human_frames.size)
        if epoch != self._perm_epoch:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x45474F, epoch]))
            self._perm, self._perm_epoch = rng.permutation(self.human_frames.size), epoch
        return int(self.human_frames[self._perm[offset]])

    def __iter__(self) -> Iterator[tuple[int, int]]:
        state = self.robot.state_dict()
        position = state["epoch"] * len(self.robot) + state["start_index"]
        for offset, robot_idx in enumerate(self.robot):
            yield int(robot_idx), self.human_at(position + offset)
