"""The exception family of :mod:`replay`."""


class ReplayError(Exception):
    """A recording or performance file could not be read or written.

    The message names the file and says what was expected.
    """
