"""The plugin's user-facing errors: each message is one line naming the file or dataset and the problem.

Library code raises them; the CLI prints them as one line on stderr and exits with 2, and Python
callers catch them like any ``ValueError``.
"""


class EgoBridgeError(ValueError):
    """Bad input or a request that cannot be carried out; the message says which file and why."""


class CoTrainingError(EgoBridgeError):
    """A human/robot dataset pair that cannot be co-trained; the message names dataset and key."""
