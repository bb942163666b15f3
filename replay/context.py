"""What a take was performed against: one type, written into and read from every recording header.

A take is only meaningful with the view and viewport its path was shown in
(and, for a studio retake of a span of keys, that span).  The studio writes
it into a native recording's header and into the ``# perftime-recording``
line of an exported CSV; ``perftime retime`` reads it back from either.
Both go through :class:`PerformedAgainst`, so a field written is a field read.

Header layout (docs/recording-format.md)::

    {"scene": ..., "target": ..., "view": ..., "viewport": [W, H],
     "extra": {"studio": {"animation": ..., "span": [a, b] | null,
                          "overlap": s | null, "method": ...}}}

Files exported by the studio before this type existed kept the same facts
under a ``"studio_export"`` object; they are read too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from replay.errors import ReplayError


def _str(v: Any) -> str | None:
    return v if isinstance(v, str) and v else None


@dataclass(frozen=True)
class PerformedAgainst:
    """The scene, target, view and viewport a take was performed against.

    Attributes
    ----------
    scene : str or None
        Path of the scene file.
    target : str or None
        ``NODE`` or ``NODE@x,y,z``, as ``--target`` takes it.
    view : str or None
        A view spec, as ``--view`` takes it.
    viewport : (int, int) or None
        Width and height in pixels the path was shown at.
    animation : str or None
        Which animation.
    span : (float, float) or None
        A partial retake: the keys' times (s, original timing) it retimes.
    overlap : float or None
        A partial retake's blend at each seam (s).
    method : str or None
        The matching method the studio used.
    """

    scene: str | None = None
    target: str | None = None
    view: str | None = None
    viewport: tuple[int, int] | None = None
    animation: str | None = None
    span: tuple[float, float] | None = None
    overlap: float | None = None
    method: str | None = None

    @property
    def partial(self) -> bool:
        """A partial retake (times only the keys of ``span``)."""
        return self.span is not None

    def to_header(self) -> dict[str, Any]:
        """The header fields (merged into a recording header or a CSV's header line)."""
        return {
            "scene": self.scene,
            "target": self.target,
            "view": self.view,
            "viewport": list(self.viewport) if self.viewport else None,
            "extra": {"studio": {"animation": self.animation, "span": list(self.span) if self.span else None,
                                 "overlap": self.overlap if self.span else None, "method": self.method}},
        }

    @classmethod
    def from_header(cls, header: dict | None, source: str = "") -> "PerformedAgainst":
        """Read it from a recording header (native or CSV); missing fields are None.

        Parameters
        ----------
        header : dict or None
        source : str
            The file, for messages.

        Raises
        ------
        ReplayError
            A field that is there but malformed (a viewport that is not two positive integers, a bad span).
        """
        h = header if isinstance(header, dict) else {}
        legacy = h.get("studio_export") if isinstance(h.get("studio_export"), dict) else {}
        extra = h.get("extra") if isinstance(h.get("extra"), dict) else {}
        studio = extra.get("studio") if isinstance(extra.get("studio"), dict) else {}

        def pick(key: str, *places: dict) -> Any:
            for d in places:
                if d.get(key) is not None:
                    return d[key]
            return None

        where = f"{source}: header" if source else "header"
        vp = pick("viewport", h, legacy)
        viewport = None
        if vp is not None:
            ok = isinstance(vp, (list, tuple)) and len(vp) == 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 and float(v).is_integer()
                for v in vp)
            if not ok:
                raise ReplayError(f"{where} viewport {vp!r}: expected [WIDTH, HEIGHT], two positive whole numbers")
            viewport = (int(vp[0]), int(vp[1]))
        sp = pick("span", studio, legacy)
        span = None
        if sp is not None:
            ok = isinstance(sp, (list, tuple)) and len(sp) >= 2 and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in sp[:2])
            if not ok or not sp[0] < sp[1]:
                raise ReplayError(f"{where} span {sp!r}: expected [FIRST, LAST], two key times in seconds, first < last")
            span = (float(sp[0]), float(sp[1]))
        ov = pick("overlap", studio, legacy)
        return cls(
            scene=_str(pick("scene", h, legacy)),
            target=_str(pick("target", h, legacy)),
            view=_str(pick("view", h, legacy)),
            viewport=viewport,
            animation=_str(pick("animation", studio, legacy)),
            span=span,
            overlap=float(ov) if isinstance(ov, (int, float)) and not isinstance(ov, bool) else None,
            method=_str(pick("method", studio, legacy)),
        )


__all__ = ["PerformedAgainst"]
