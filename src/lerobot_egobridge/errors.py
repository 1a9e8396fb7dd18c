"""The plugin's user-facing errors: each message is one line naming the file or dataset and the problem.

Library code raises them; the CLI prints them as one line on stderr and exits with 2, and Python
callers catch them like any ``ValueError``.
"""

from collections.abc import Iterator
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager


class EgoBridgeError(ValueError):
    """Bad input or a request that cannot be carried out; the message says which file and why."""


class CoTrainingError(EgoBridgeError):
    """A human/robot dataset pair that cannot be co-trained; the message names dataset and key."""


@contextmanager
def process_death_named(name: str, kind: str) -> Iterator[None]:
    """A worker process that died (killed, out of memory, a crashed decoder or renderer) becomes one line
    naming what it worked on, not a traceback from deep inside ``concurrent.futures``."""
    try:
        yield
    except BrokenProcessPool as err:
        raise EgoBridgeError(f"{name}: a {kind} process died ({err})") from None
