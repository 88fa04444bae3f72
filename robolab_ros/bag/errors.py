"""The one error type of the bag tools: a bad bag, option or topic, reported in one line."""

from robolab_ros.errors import InputError


class BagError(InputError):
    """A bag, storage, topic or option the bag tools cannot use (the message says which)."""
