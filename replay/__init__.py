"""Recording and replaying performances.

Issue 2 brings the CSV performance reader; the native recording format and
the replay device come with the capture core.
"""

from replay.csvfile import read_performance_csv, write_performance_csv
from replay.errors import ReplayError

__all__ = ["read_performance_csv", "write_performance_csv", "ReplayError"]
