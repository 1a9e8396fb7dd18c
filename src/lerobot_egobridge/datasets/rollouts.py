"""Expert rollouts for the simulated collectors (``collect-pusht``, ``collect-viperx``), in spawned processes.

A collector submits tries in the order it will write them and fetches their results in that order, so a
run writes what one process writes. Tries may run ahead of the writer and be cancelled, when an earlier
result shows they were rolled out on a wrong guess. With one worker a try runs in this process when its
result is fetched: the same code path, with no process start-up and no work wasted on a cancelled try.
A process that dies is an error naming the collection, never a hang.
"""

from __future__ import annotations

import multiprocessing as mp
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from lerobot_egobridge.errors import process_death_named

Rollout = Callable[[Any], Any]
"""One try: a job (seed, scene options) in, a picklable result out."""

_rollout: Rollout | None = None  # a rollout process's own, made once by _start


def _start(make_rollout: Callable[[], Rollout]) -> None:
    global _rollout
    _rollout = make_rollout()


def _run(job: Any) -> Any:
    return _rollout(job)


class _Deferred(Future):
    """A try of the one-worker pool: it rolls out when its result is first asked for."""

    def __init__(self, run: Callable[[], Any]) -> None:
        super().__init__()
        self._run = run

    def result(self, timeout: float | None = None) -> Any:
        if not self.done() and self.set_running_or_notify_cancel():  # a cancelled one is done: it never runs
            try:
                self.set_result(self._run())
            except BaseException as err:
                self.set_exception(err)
        return super().result(timeout)


class RolloutPool:
    """``workers`` processes, each calling ``make_rollout()`` once (a picklable factory: the scene is built
    once per process) and then the rollout it returns on each job. A rollout with a ``close()`` is closed
    when the pool is, in this process; in a worker process it ends with the process."""

    def __init__(self, workers: int, make_rollout: Callable[[], Rollout], name: str) -> None:
        self.workers, self.name = max(1, workers), name
        self._make, self._inline, self._closed = make_rollout, None, False
        self._executor = (
            ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"), initializer=_start,
                                initargs=(make_rollout,))  # fmt: skip
            if self.workers > 1
            else None
        )

    def __enter__(self) -> RolloutPool:
        return self

    def __exit__(self, error: type[BaseException] | None, *_: object) -> None:
        self.close(wait=error is None)

    def submit(self, job: Any) -> Future:
        if self._executor is None:
            return _Deferred(lambda: self._inline_rollout()(job))
        with process_death_named(self.name, "rollout"):  # a pool that lost a process refuses new tries too
            return self._executor.submit(_run, job)

    def result(self, future: Future) -> Any:
        with process_death_named(self.name, "rollout"):
            return future.result()

    def ordered(self, jobs: Iterable[Any]) -> Iterator[Any]:
        """Results of ``jobs`` in order, ``2 * workers`` in flight: a caller that stops early wastes little."""
        todo, pending, end = iter(jobs), deque(), object()
        try:
            while True:
                while len(pending) < 2 * self.workers and (job := next(todo, end)) is not end:
                    pending.append(self.submit(job))
                if not pending:
                    return
                yield self.result(pending.popleft())
        finally:
            for future in pending:
                future.cancel()

    def close(self, wait: bool = True) -> None:
        """Stop the processes (after the tries they are running, unless ``wait`` is False: an error is on its
        way) and close this process's rollout."""
        self._closed = True
        if self._executor is not None:
            self._executor.shutdown(wait=wait, cancel_futures=True)
        if self._inline is not None and callable(getattr(self._inline, "close", None)):
            self._inline.close()
        self._inline = None

    def _inline_rollout(self) -> Rollout:
        if self._closed:
            raise RuntimeError(f"{self.name}: a try fetched after its rollout pool was closed")
        if self._inline is None:
            self._inline = self._make()
        return self._inline
