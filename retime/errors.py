"""The exception family of :mod:`retime`."""


class RetimeError(Exception):
    """Base of every error :mod:`retime` raises on bad input.

    Messages say what was wrong, what was expected, and what to try.
    """


class SceneError(RetimeError):
    """A scene file or scene object is invalid or unsupported."""


class CurveError(RetimeError):
    """An animation curve is malformed."""


class PerformanceError(RetimeError):
    """A timing path (performance) cannot be used."""


class CorrespondenceError(RetimeError):
    """Features could not be put into correspondence."""
