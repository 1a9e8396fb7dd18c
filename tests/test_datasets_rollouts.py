"""The simulated collectors' expert-rollout pool: job order, running ahead, cancelling, a dead process."""

from __future__ import annotations

import os
from concurrent.futures import CancelledError

import pytest

from lerobot_egobridge.datasets.rollouts import RolloutPool
from lerobot_egobridge.errors import EgoBridgeError


class _Square:
    """A rollout with a scene of its own: the process id that built it shows where a job ran."""

    def __init__(self) -> None:
        self.built_in = os.getpid()
        self.closed = False

    def __call__(self, job: int) -> tuple[int, int]:
        if job < 0:
            os._exit(3)  # a rollout process that dies (a segfaulting renderer, the OOM killer)
        return job * job, self.built_in

    def close(self) -> None:
        self.closed = True


def test_processes_return_what_one_process_returns_in_job_order() -> None:
    with RolloutPool(1, _Square, "inline") as inline, RolloutPool(2, _Square, "spawned") as spawned:
        one = list(inline.ordered(range(7)))
        two = list(spawned.ordered(range(7)))
    assert [r for r, _ in one] == [r for r, _ in two] == [j * j for j in range(7)]
    assert {pid for _, pid in one} == {os.getpid()}
    assert os.getpid() not in {pid for _, pid in two}  # rolled out in the spawned processes


def test_one_worker_rolls_a_try_out_when_fetched_never_when_cancelled_and_closes_its_scene() -> None:
    ran = []

    class Counting(_Square):
        def __call__(self, job: int) -> tuple[int, int]:
            ran.append(job)
            return super().__call__(job)

    pool = RolloutPool(1, Counting, "inline")
    first, second, third = pool.submit(1), pool.submit(2), pool.submit(3)
    assert ran == []
    assert second.cancel()
    assert pool.result(third)[0] == 9 and pool.result(first)[0] == 1
    assert ran == [3, 1]
    with pytest.raises(CancelledError):
        pool.result(second)
    scene = pool._inline
    pool.close()
    assert scene.closed


class _Recording(RolloutPool):
    """Keeps every try it hands out."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers, _Square, "recording")
        self.futures = []

    def submit(self, job: int):
        self.futures.append(super().submit(job))
        return self.futures[-1]


@pytest.mark.parametrize("workers", [1, 2])
def test_stopping_early_cancels_the_tries_run_ahead(workers: int) -> None:
    with _Recording(workers) as pool:
        for result, _ in pool.ordered(range(100)):
            if result == 4:
                break
        assert len(pool.futures) == 3 + 2 * workers - 1  # 2 * workers in flight
        assert [f.done() and not f.cancelled() for f in pool.futures[:3]] == [True] * 3
        # none is left pending: cancelled, or already handed to a process (which cannot be taken back)
        assert all(f.cancelled() or f.running() or f.done() for f in pool.futures[3:])
        if workers == 1:  # nothing runs ahead in this process: every try not fetched was cancelled
            assert all(f.cancelled() for f in pool.futures[3:])


def test_a_try_that_fails_raises_its_error_at_every_fetch() -> None:
    with RolloutPool(1, _Square, "inline") as pool:
        bad = pool.submit("not a number")
        for _ in range(2):
            with pytest.raises(TypeError):
                pool.result(bad)
    with pytest.raises(RuntimeError, match="after its rollout pool was closed"):
        pool.result(pool.submit(1))


def test_a_dead_rollout_process_is_an_error_naming_the_collection_not_a_hang() -> None:
    with RolloutPool(2, _Square, "/data/demos") as pool:
        assert [r for r, _ in pool.ordered([1, 2])] == [1, 4]  # the processes started and rolled out
        with pytest.raises(EgoBridgeError, match=r"^/data/demos: a rollout process died"):
            list(pool.ordered([1, 2, -1, 4, 5, 6]))
        with pytest.raises(EgoBridgeError, match=r"^/data/demos: a rollout process died"):
            pool.submit(7)  # a broken pool refuses new tries with the same error
