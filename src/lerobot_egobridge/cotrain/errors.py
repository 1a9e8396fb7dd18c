"""The one error type of co-training set-up."""


class CoTrainingError(ValueError):
    """A human/robot dataset pair that cannot be co-trained; the message names dataset and key."""
