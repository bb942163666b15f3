"""What a take was performed against, as every recording header says it.

The type and its header layout live in the core, beside the take it
describes: :class:`retime.performance.PerformedAgainst`
(``to_header`` / ``from_header``, docs/recording-format.md).  The studio
writes it into a native recording's header and into the
``# perftime-recording`` line of an exported CSV; ``perftime retime`` reads
it back from either.  This module names it where the recordings are.
"""

from __future__ import annotations

from retime.performance import PerformedAgainst

__all__ = ["PerformedAgainst"]
