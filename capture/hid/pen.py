"""Decode pen-tablet input reports into samples (pure: bytes in, samples out).

Reports are read through :class:`~capture.hid.layout.PenLayout` s (where each
pen value sits in a report: :mod:`capture.hid.layout`, from a descriptor or a
profile).  :class:`PenDecoder` turns a batch of reports into
:data:`~capture.samples.SAMPLE_DTYPE` samples, vectorised with numpy:

- ``x``, ``y`` in millimetres from the tablet's origin (top left, y down),
  or device counts when neither the descriptor nor a profile gives a size;
- ``pressure`` normalised to 0..1 (0 while hovering);
- ``tilt_x``, ``tilt_y`` in degrees (NaN without tilt sensors);
- ``buttons``: bit 0 tip, bit 1 barrel, bit 2 secondary barrel;
- ``flags``: ``FLAG_IN_RANGE | FLAG_VALID`` while the pen is in range,
  ``FLAG_CONTACT`` while the tip (or eraser) touches, ``FLAG_ERASER`` for
  the eraser end.  Out of range: no flags, positions and tilt NaN.

:func:`pen_states`, :func:`transitions` and :func:`strokes` read states,
state changes and contact strokes off decoded samples.
"""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import replace
from typing import Iterable, Sequence

import numpy as np

from capture.hid.layout import BitField, PenLayout, harmonise_units
from capture.hid.errors import ReportError
from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE, empty_samples

#: pen states of :func:`pen_states`
STATE_OUT, STATE_HOVER, STATE_CONTACT, STATE_ERASER_HOVER, STATE_ERASER_CONTACT = 0, 1, 2, 3, 4
STATE_NAMES = ("out of range", "hovering", "in contact", "eraser hovering", "eraser in contact")


# -- decoding --------------------------------------------------------------------------
def as_report_array(reports: Sequence[bytes] | np.ndarray, length: int) -> np.ndarray:
    """Stack equal-length reports into an ``(n, length)`` uint8 array (no copy for arrays)."""
    if isinstance(reports, np.ndarray):
        arr = np.asarray(reports, dtype=np.uint8)
        if arr.ndim != 2:
            raise ReportError(f"expected reports as an (n, length) uint8 array, got shape {arr.shape}")
        return arr
    return np.frombuffer(b"".join(bytes(r) for r in reports), dtype=np.uint8).reshape(-1, length)


_log = logging.getLogger("capture.hid")


class PenDecoder:
    """Decode pen reports of one or more layouts into samples.

    Parameters
    ----------
    layouts : sequence of PenLayout
        One per report id (the first layout wins where ids repeat).  Their
        units are made consistent (:func:`harmonise_units`).
    allow_padding : bool
        Accept reports longer than the layout (hidapi on Windows pads every
        report to the device's longest); the extra bytes are ignored.

    Attributes
    ----------
    ignored : int
        Reports skipped because their id belongs to no pen layout (pad
        buttons, mouse-mode reports...).
    rejected : int
        Reports of a pen id but the wrong length (non-strict decoding only).
    decoded : int
        Samples produced so far.
    ignored_ids : collections.Counter
        Report id -> reports ignored (what :meth:`empty_take_problem` names).
    warnings : list of str
        One line per field whose raw values went past its declared logical
        maximum (each also logged once on logger ``capture.hid``).
    learned : dict of (int, str) to int
        (report id, field) -> the largest raw count seen past the declared
        maximum; the field's range is that from then on.
    notes : list of str
        What the decoder decided about the stream (e.g. which reading of
        the in-range bits a tablet uses).
    """

    def __init__(self, layouts: Sequence[PenLayout], *, allow_padding: bool = False) -> None:
        if not layouts:
            raise ReportError("PenDecoder: no pen layout given; the descriptor describes no pen and no profile matches")
        self.layouts: dict[int, PenLayout] = {}
        for lay in harmonise_units(layouts):
            self.layouts.setdefault(lay.report_id, lay)
        self.allow_padding = allow_padding
        self.ignored = 0
        self.rejected = 0
        self.decoded = 0
        self.ignored_ids: Counter = Counter()
        self.warnings: list[str] = []
        self.learned: dict[tuple[int, str], int] = {}
        self.notes: list[str] = []
        self._polarity: dict[int, list[int]] = {}

    @property
    def primary(self) -> PenLayout:
        """The first layout (its units and extent describe the stream)."""
        return next(iter(self.layouts.values()))

    @property
    def expected_ids(self) -> list[int]:
        """Report ids the decoder turns into samples."""
        return sorted(self.layouts)

    def empty_take_problem(self) -> str | None:
        """Why a take gave no sample although reports came, or None.

        Returns
        -------
        str or None
            A sentence naming the report ids seen (with counts) and the ones
            expected, when every report was ignored or rejected; None when
            samples were decoded or no report came at all.
        """
        return empty_take_message(self.decoded, self.ignored_ids, self.rejected, self.expected_ids)

    def _layout_for(self, report: bytes) -> PenLayout:
        if not report:
            raise ReportError("empty report: expected at least a report-id byte", 0)
        rid = report[0]
        lay = self.layouts.get(rid) or self.layouts.get(0)
        if lay is None:
            known = ", ".join(str(k) for k in self.layouts)
            raise ReportError(f"report id {rid}: expected one of the pen report ids {known}", 0)
        n = len(report)
        if n < lay.report_length or (n > lay.report_length and not self.allow_padding):
            raise ReportError(f"report id {rid} is {n} bytes: expected {lay.report_length}", min(n, lay.report_length))
        return lay

    def decode_report(self, report: bytes, t: float = float("nan")) -> np.ndarray:
        """Decode one report into one sample (shape (1,)).

        Raises
        ------
        ReportError
            Empty report, an id no pen layout has, or the wrong length.
        """
        lay = self._layout_for(bytes(report))
        arr = np.frombuffer(bytes(report)[: lay.report_length], dtype=np.uint8).reshape(1, -1)
        return self.decode_array(arr, np.array([t], dtype=np.float64), lay)

    def decode(self, reports: Iterable[bytes], t: Sequence[float] | np.ndarray | None = None, *, strict: bool = True) -> np.ndarray:
        """Decode a batch of reports of any ids, in order.

        Parameters
        ----------
        reports : iterable of bytes
            Reports as read (report-id byte first when the device uses ids).
        t : array_like of float, shape (n,), optional
            Host time of each report in seconds; NaN when omitted.
        strict : bool
            Raise on a pen report of the wrong length (default); otherwise
            skip it and count it in :attr:`rejected`.  Reports of other ids
            are always skipped and counted in :attr:`ignored` and
            :attr:`ignored_ids`.

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, dtype SAMPLE_DTYPE, one sample per pen report, in input order.
        """
        reps = [bytes(r) for r in reports]
        times = np.full(len(reps), np.nan) if t is None else np.asarray(t, dtype=np.float64)
        if times.shape != (len(reps),):
            raise ReportError(f"decode: expected {len(reps)} times, got shape {times.shape}")
        groups: dict[int, list[int]] = {}
        layouts = self.layouts
        fallback = layouts.get(0)
        for k, r in enumerate(reps):
            rid = r[0] if r else -1
            lay = layouts.get(rid) or fallback
            if lay is None:
                self.ignored += 1
                self.ignored_ids[rid] += 1
                continue
            n = len(r)
            if n != lay.report_length and (n < lay.report_length or not self.allow_padding):
                if strict:
                    raise ReportError(f"report {k} (id {rid}) is {n} bytes: expected {lay.report_length}", min(n, lay.report_length))
                self.rejected += 1
                continue
            groups.setdefault(lay.report_id, []).append(k)
        if not groups:
            return empty_samples(0)
        if len(groups) == 1:
            (rid, idx), = groups.items()
            lay = layouts[rid]
            L = lay.report_length
            arr = as_report_array([reps[k][:L] for k in idx] if self.allow_padding else [reps[k] for k in idx], L)
            return self.decode_array(arr, times[idx] if len(idx) != len(reps) else times, lay)
        parts, order = [], []
        for rid, idx in groups.items():
            lay = layouts[rid]
            arr = as_report_array([reps[k][: lay.report_length] for k in idx], lay.report_length)
            parts.append(self.decode_array(arr, times[idx], lay))
            order.extend(idx)
        out = np.concatenate(parts)
        return out[np.argsort(np.asarray(order), kind="stable")]

    def _past_maximum(self, lay: PenLayout, name: str, top: int) -> PenLayout:
        """Learn a field's range from a raw count past its declared maximum; warn once per field."""
        bf = getattr(lay, name)
        key = (lay.report_id, name)
        first = key not in self.learned
        self.learned[key] = top
        if name == "pressure":
            span = max(top - bf.logical_min, 1)
            new = replace(bf, scale=1.0 / span, offset=-bf.logical_min / span, logical_max=top)
            lay = replace(lay, pressure=new, max_pressure_count=top)
        else:  # positions keep their mm per count; the extent grows
            new = replace(bf, logical_max=top)
            ext = abs(new.scale * (top - bf.logical_min))
            lay = replace(lay, **{name: new, ("width" if name == "x" else "height"): ext})
        if first:
            msg = (
                f"report {lay.report_id} {name}: raw value {top} is past the declared logical maximum {bf.logical_max}; "
                f"the range 0..{top} is used from now on"
                + (" (pressure is normalised to it; reports decoded before this are not re-scaled)" if name == "pressure" else "")
            )
            self.warnings.append(msg)
            _log.warning("%s", msg)
        if self.layouts.get(lay.report_id) is not None:
            self.layouts[lay.report_id] = lay
        return lay

    def _detect_in_range(self, lay: PenLayout, data: np.ndarray) -> PenLayout:
        """Decide which meaning of the in-range bits a stream uses (an ``in_range_bit`` quirk with ``detect``).

        Evidence accumulates per report id: a touching report (tip bit) with
        the declared In Range bit clear but the marker bit set means the
        quirk's reading; with it set, the declared one.  Without three
        touches, the state most of 32 reports are in counts as "in range"
        (a leaving report comes once).  Until then each batch uses the
        current leader; once decided, the layout is fixed and a note says so.
        """
        det = lay.extra["in_range_detect"]
        rid = lay.report_id
        declared = det["declared"].truth(data)
        marker = BitField(det["marker_bit"], 1).truth(data)
        tip = BitField(det["tip_bit"], 1).truth(data)
        ev = self._polarity.setdefault(rid, [0, 0, 0, 0])
        ev[0] += int((tip & declared).sum())
        ev[1] += int((tip & ~declared & marker).sum())
        ev[2] += int(declared.sum())
        ev[3] += int((~declared & marker).sum())
        decided = ev[0] + ev[1] >= 3 or ev[2] + ev[3] >= 32
        quirk_reading = ev[1] > ev[0] if ev[0] != ev[1] else ev[3] >= ev[2]
        chosen = det["quirk"] if quirk_reading else det["declared"]
        if not decided:
            return replace(lay, in_range=chosen)
        extra = {k: v for k, v in lay.extra.items() if k != "in_range_detect"}
        quirks = lay.quirks if quirk_reading else tuple(q for q in lay.quirks if q != det["id"])
        new = replace(lay, in_range=chosen, extra=extra, quirks=quirks)
        msg = (
            f"report {rid}: in range read from bits {det['declared'].bit_offset % 8}-{det['marker_bit'] % 8} of byte "
            f"{det['marker_bit'] // 8} equal to binary 10, as quirk {det['id']} says (touches with the declared In Range bit clear: "
            f"{ev[1]}, set: {ev[0]})"
            if quirk_reading
            else f"report {rid}: the In Range bit means what the descriptor declares (quirk {det['id']} not needed: touches with it set: {ev[0]}, clear: {ev[1]})"
        )
        self.notes.append(msg)
        _log.info("%s", msg)
        if rid in self.layouts:
            self.layouts[rid] = new
        return new

    def decode_array(self, data: np.ndarray, t: np.ndarray | None = None, layout: PenLayout | None = None) -> np.ndarray:
        """Decode reports of one layout held as rows of a uint8 array (the fast path).

        Parameters
        ----------
        data : numpy.ndarray of uint8, shape (n, length)
            ``length >= layout.report_length``; the report-id byte is not checked.
        t : numpy.ndarray, shape (n,), optional
            Host times in seconds.
        layout : PenLayout, optional
            The layout (default :attr:`primary`).

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``, dtype SAMPLE_DTYPE.

        Notes
        -----
        Raw pressure or X/Y counts past the field's declared logical maximum
        are not clipped silently: the first time per field a warning says
        which field and the largest count seen (:attr:`warnings`), and that
        range is used from then on (:attr:`learned`).
        """
        lay = layout or self.primary
        if (self.learned or self.notes) and layout is not None:
            cur = self.layouts.get(layout.report_id)
            if cur is not None and cur is not layout and cur.source == layout.source:
                lay = cur  # a range learned since the caller took the layout
        if data.ndim != 2 or data.shape[1] < lay.needed_bytes:
            raise ReportError(f"decode_array: expected shape (n, >= {lay.needed_bytes}), got {data.shape}")
        n = data.shape[0]
        out = np.empty(n, dtype=SAMPLE_DTYPE)
        out["t"] = np.nan if t is None else t
        out["device_t"] = np.nan
        out["z"] = np.nan
        if n == 0:
            return out
        if lay.extra and "in_range_detect" in lay.extra:
            lay = self._detect_in_range(lay, data)
        in_range = lay.in_range.truth(data) if lay.in_range is not None else None
        all_in = in_range is None or bool(in_range.all())
        if in_range is None:
            in_range = np.ones(n, dtype=bool)
        cx, cy = lay.x.counts(data), lay.y.counts(data)
        cp = lay.pressure.counts(data) if lay.pressure is not None else None
        if all_in or in_range.any():  # out-of-range reports may hold anything (0x7fff, stale values): not checked
            for name, c in (("pressure", cp), ("x", cx), ("y", cy)):
                bf = getattr(lay, name)
                if c is None or bf.logical_max <= bf.logical_min:
                    continue
                top = int(c.max() if all_in else c[in_range].max())
                if top > bf.logical_max:
                    lay = self._past_maximum(lay, name, top)
        tip = lay.tip.truth(data) if lay.tip is not None else None
        pressure = np.clip(lay.pressure.offset + lay.pressure.scale * cp, 0.0, 1.0) if cp is not None else None
        if tip is None:
            tip = pressure > 0 if pressure is not None else np.zeros(n, dtype=bool)
        if not all_in:
            tip &= in_range
        eraser = None
        for bf in (lay.invert, lay.eraser):
            if bf is not None:
                e = bf.truth(data)
                eraser = e if eraser is None else eraser | e
        if eraser is not None and not all_in:
            eraser &= in_range
        nan = np.float64(np.nan)
        xv = lay.x.offset + lay.x.scale * cx
        yv = lay.y.offset + lay.y.scale * cy
        if all_in:
            out["x"] = xv
            out["y"] = yv
            out["pressure"] = pressure if pressure is not None else np.nan
            out["tilt_x"] = lay.tilt_x.values(data) if lay.tilt_x is not None else np.nan
            out["tilt_y"] = lay.tilt_y.values(data) if lay.tilt_y is not None else np.nan
        else:
            out["x"] = np.where(in_range, xv, nan)
            out["y"] = np.where(in_range, yv, nan)
            out["pressure"] = np.where(in_range, pressure, 0.0) if pressure is not None else np.nan
            out["tilt_x"] = np.where(in_range, lay.tilt_x.values(data), nan) if lay.tilt_x is not None else np.nan
            out["tilt_y"] = np.where(in_range, lay.tilt_y.values(data), nan) if lay.tilt_y is not None else np.nan
        buttons = tip.astype(np.uint32)
        if lay.barrel is not None:
            b = lay.barrel.truth(data)
            buttons |= (b if all_in else b & in_range).astype(np.uint32) << np.uint32(1)
        if lay.secondary_barrel is not None:
            b = lay.secondary_barrel.truth(data)
            buttons |= (b if all_in else b & in_range).astype(np.uint32) << np.uint32(2)
        out["buttons"] = buttons
        if all_in:
            flags = np.full(n, FLAG_IN_RANGE | FLAG_VALID, dtype=np.uint16)
        else:
            flags = np.where(in_range, FLAG_IN_RANGE | FLAG_VALID, 0).astype(np.uint16)
        flags |= tip.astype(np.uint16) * np.uint16(FLAG_CONTACT)
        if eraser is not None:
            flags |= eraser.astype(np.uint16) * np.uint16(FLAG_ERASER)
        out["flags"] = flags
        self.decoded += n
        return out


def empty_take_message(decoded: int, ignored_ids: Counter | dict, rejected: int, expected: Sequence[int]) -> str | None:
    """The sentence for a take whose every report was ignored (None if it is not such a take).

    Parameters
    ----------
    decoded : int
        Samples decoded.
    ignored_ids : mapping of int to int
        Report id -> reports ignored (-1 for empty reports).
    rejected : int
        Reports of a pen id with the wrong length.
    expected : sequence of int
        Report ids the decoder decodes.
    """
    seen = sum(ignored_ids.values()) + rejected
    if decoded or not seen:
        return None
    ids = ", ".join(f"{rid} ({k} report{'s' if k != 1 else ''})" for rid, k in sorted(ignored_ids.items()))
    parts = [f"every one of the {seen} reports was ignored: report ids seen: {ids or 'none'}"]
    if rejected:
        parts.append(f"{rejected} report(s) of a pen id had the wrong length")
    parts.append(f"the pen layout(s) expect report id(s) {', '.join(str(r) for r in expected) or 'none'}")
    return "; ".join(parts) + (
        ". The tablet sends reports its descriptor does not describe as a pen (a vendor mode or quirk perftime does not know): "
        "record a capture (raw=FILE) and open an issue with it, or try another interface=N"
    )


# -- states, transitions, strokes -----------------------------------------------------------
def pen_states(samples: np.ndarray) -> np.ndarray:
    """The pen state of each sample (``STATE_*``, uint8, shape (n,))."""
    f = samples["flags"]
    inr = (f & FLAG_IN_RANGE) != 0
    con = (f & FLAG_CONTACT) != 0
    era = (f & FLAG_ERASER) != 0
    st = np.where(con, STATE_CONTACT, STATE_HOVER)
    st = np.where(era, st + 2, st)
    return np.where(inr, st, STATE_OUT).astype(np.uint8)


TRANSITION_DTYPE = np.dtype([("index", "<i8"), ("t", "<f8"), ("before", "u1"), ("after", "u1")])


def transitions(samples: np.ndarray) -> np.ndarray:
    """Where the pen state changes.

    Returns
    -------
    numpy.ndarray
        Dtype :data:`TRANSITION_DTYPE`: the index and time of the first
        sample in the new state, the state before and after.
    """
    st = pen_states(samples)
    k = np.nonzero(st[1:] != st[:-1])[0] + 1
    out = np.empty(k.shape[0], dtype=TRANSITION_DTYPE)
    out["index"] = k
    out["t"] = samples["t"][k]
    out["before"] = st[k - 1]
    out["after"] = st[k]
    return out


def strokes(samples: np.ndarray) -> list[tuple[int, int]]:
    """Contact strokes as ``(start, stop)`` index ranges (``samples[start:stop]`` all touch)."""
    con = (samples["flags"] & FLAG_CONTACT) != 0
    d = np.diff(np.concatenate([[0], con.astype(np.int8), [0]]))
    starts = np.nonzero(d == 1)[0]
    stops = np.nonzero(d == -1)[0]
    return list(zip(starts.tolist(), stops.tolist()))


__all__ = [
    "as_report_array",
    "empty_take_message",
    "PenDecoder",
    "pen_states",
    "transitions",
    "strokes",
    "STATE_OUT",
    "STATE_HOVER",
    "STATE_CONTACT",
    "STATE_ERASER_HOVER",
    "STATE_ERASER_CONTACT",
    "STATE_NAMES",
]
