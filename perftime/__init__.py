"""perftime: act out the timing of a keyframe animation and retime its keys to match."""

__version__ = "0.1.0"
