"""CoTrainingSampler: which human frame joins each robot frame.

The robot order is LeRobot's own ``EpisodeAwareSampler`` (seeded, resumable). The human order is a
seeded permutation of all usable human frames, cycled across human epochs: the k-th robot sample
of the run (counted across robot epochs) meets human position k. So the pairing is a pure function
of (seed, step) — every accelerate rank computes the same stream and ``BatchSamplerShard`` deals
disjoint batches to the ranks — and all human frames are used even when humans outnumber robots.

One optimisation step reads ``window`` = batch size x ranks consecutive positions. Within a human
epoch those are distinct frames; across an epoch boundary the next permutation's first
``window - 1`` entries are swapped away from the previous epoch's last ``window - 1``, so no human
frame is shared by two ranks (or twice in a batch) in one step.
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
        window: int = 1,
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
        self.window = window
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
            self._perm, self._perm_epoch = self._epoch_permutation(epoch), epoch
        return int(self.human_frames[self._perm[offset]])

    def _raw_permutation(self, epoch: int) -> np.ndarray:
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 0x45474F, epoch]))
        return rng.permutation(self.human_frames.size)

    def _epoch_permutation(self, epoch: int) -> np.ndarray:
        perm = self._raw_permutation(epoch)
        n, w = perm.size, self.window - 1
        if epoch == 0 or w <= 0 or n < 3 * (w + 1):
            return perm  # too few human frames to keep a step free of repeats: nothing to repair
        # Only the head and the middle are ever swapped, so every epoch's tail is its raw tail.
        previous_tail = set(self._raw_permutation(epoch - 1)[n - w :].tolist())
        spare = (j for j in range(w, n - w) if int(perm[j]) not in previous_tail)
        for i in range(w):
            if int(perm[i]) in previous_tail:
                j = next(spare)
                perm[i], perm[j] = perm[j], perm[i]
        return perm

    def __iter__(self) -> Iterator[tuple[int, int]]:
        state = self.robot.state_dict()
        position = state["epoch"] * len(self.robot) + state["start_index"]
        for offset, robot_idx in enumerate(self.robot):
            yield int(robot_idx), self.human_at(position + offset)
