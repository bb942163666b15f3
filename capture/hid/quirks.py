"""Vendor quirks as data: ``quirks.json`` and how its entries change pen layouts.

Real tablets depart from their report descriptors in a few recurring ways
(the *classes* of ``quirks.json``): the in-range bit sits elsewhere, a value
is big-endian, raw values pass the declared maximum, a report id is sent
that the descriptor does not declare, the pen comes in a report filed under
a mouse, or X/Y carry no length unit although the tablet's size is known.
Each entry names its class, the models it is known on, how it is recognised
(``match``) and where the fact comes from (``source``).

:func:`apply_quirks` is pure: a parsed descriptor, the layouts found in it
and the device's ids in; the corrected layouts and the entries applied out.
:func:`resolve_layouts` adds the sizes of :mod:`capture.hid.profiles`
(OpenTabletDriver's figures) for layouts still in counts.
:func:`validate_quirks` checks the file (the test suite runs it).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

from capture.hid.descriptor import DIG_IN_RANGE, GD_X, GD_Y, PAGE_BUTTON, ReportDescriptor
from capture.hid.errors import ProfileError, ReportError
from capture.hid.layout import BitField, PenLayout, layout_from_report, layouts_from_descriptor, usage_map

QUIRKS_PATH = Path(__file__).with_name("quirks.json")
CLASSES = ("in_range_bit", "physical_placeholder", "byte_order", "logical_max", "extra_report", "absolute_report", "size")
_FIELDS = ("x", "y", "pressure", "tilt_x", "tilt_y") + PenLayout.STATE_NAMES


@dataclass(frozen=True)
class Quirk:
    """One entry of ``quirks.json``.

    Attributes
    ----------
    id, cls : str
        Entry id and quirk class (one of :data:`CLASSES`).
    models : tuple of str
        Models it is known on.
    match : dict
        ``vendor_id``/``product_id`` or ``vendor_ids`` (hex strings),
        optional ``report_id`` and class checks (``in_range_bit``,
        ``padding_bit``).
    params : dict
        The entry as stored (class parameters included).
    source : str
        Where the fact was learned.
    """

    id: str
    cls: str
    models: tuple[str, ...]
    match: dict[str, Any]
    params: dict[str, Any]
    source: str

    def matches_device(self, vendor_id: int, product_id: int) -> bool:
        """Whether the entry applies to a device with these ids (report checks aside)."""
        m = self.match
        vids = [int(v, 16) for v in m.get("vendor_ids", [])] or ([int(m["vendor_id"], 16)] if "vendor_id" in m else [])
        if vids and vendor_id not in vids:
            return False
        if "product_id" in m and int(m["product_id"], 16) != product_id:
            return False
        return True


def _hex4(v: Any) -> bool:
    return isinstance(v, str) and re.fullmatch(r"[0-9a-f]{4}", v) is not None


def validate_quirks(doc: Any) -> list[str]:
    """Every problem of a quirks document (empty: well formed and no collisions).

    Checks the header, that each entry has an id (unique), a known class, a
    non-empty ``source`` and ``models``, ids as 4 lower-case hex digits, the
    parameters its class needs, and that no two entries of the same class
    match the same ids and report id.
    """
    p: list[str] = []
    if not isinstance(doc, dict) or doc.get("format") != "perftime-tablet-quirks" or doc.get("version") != 1:
        return ["header: expected {'format': 'perftime-tablet-quirks', 'version': 1, ...}"]
    classes = doc.get("classes", {})
    for c in CLASSES:
        if not classes.get(c):
            p.append(f"classes: {c!r} is not described")
    ids: set[str] = set()
    seen: dict[tuple, str] = {}
    for k, e in enumerate(doc.get("quirks", [])):
        w = f"quirks[{k}]"
        if not isinstance(e, dict):
            p.append(f"{w}: expected an object")
            continue
        qid = e.get("id")
        if not qid or qid in ids:
            p.append(f"{w}: missing or duplicate id {qid!r}")
        ids.add(qid)
        w = f"quirk {qid}"
        cls = e.get("class")
        if cls not in CLASSES:
            p.append(f"{w}.class: {cls!r} is not one of {', '.join(CLASSES)}")
        if not e.get("source"):
            p.append(f"{w}: no 'source' saying where the fact comes from")
        if not e.get("models"):
            p.append(f"{w}: no 'models' it is known on")
        m = e.get("match")
        if not isinstance(m, dict) or not ("vendor_id" in m or "vendor_ids" in m):
            p.append(f"{w}.match: expected an object with vendor_id or vendor_ids")
            continue
        vids = m.get("vendor_ids", [m.get("vendor_id")])
        for v in list(vids) + ([m["product_id"]] if "product_id" in m else []):
            if not _hex4(v):
                p.append(f"{w}.match: expected 4 lower-case hex digits, got {v!r}")
        rid = m.get("report_id")
        if rid is not None and not (isinstance(rid, int) and 1 <= rid <= 255):
            p.append(f"{w}.match.report_id: expected 1..255")
        if cls == "in_range_bit":
            ir = e.get("in_range", {})
            if not (isinstance(ir, dict) and isinstance(ir.get("bit"), int) and isinstance(ir.get("size"), int) and 1 <= ir["size"] <= 8):
                p.append(f"{w}.in_range: expected {{'bit': int, 'size': 1..8, 'equals': int}}")
            if rid is None:
                p.append(f"{w}.match: an in_range_bit quirk needs report_id")
            det = e.get("detect")
            if det is not None and not (isinstance(det, dict) and all(isinstance(det.get(k), int) for k in ("declared_bit", "marker_bit", "tip_bit"))):
                p.append(f"{w}.detect: expected {{'declared_bit': int, 'marker_bit': int, 'tip_bit': int}}")
        elif cls == "byte_order":
            if e.get("field") not in _FIELDS or e.get("byte_order") != "big":
                p.append(f"{w}: expected 'field' (a pen field) and 'byte_order': 'big'")
        elif cls == "logical_max":
            if e.get("field") not in _FIELDS or not (isinstance(e.get("logical_max"), int) and e["logical_max"] > 0):
                p.append(f"{w}: expected 'field' (a pen field) and a positive int 'logical_max'")
        elif cls == "extra_report":
            r = e.get("report", {})
            problems = _check_report_spec(r)
            p.extend(f"{w}.report: {x}" for x in problems)
        elif cls == "absolute_report":
            b = e.get("buttons", {})
            if rid is None or not isinstance(b, dict) or "tip" not in b or any(n not in PenLayout.STATE_NAMES for n in b):
                p.append(f"{w}: expected match.report_id and 'buttons' mapping pen states (tip at least) to button numbers")
        elif cls == "physical_placeholder":
            pm = m.get("physical_max")
            if not (isinstance(pm, list) and len(pm) == 2 and all(isinstance(v, int) for v in pm) and isinstance(m.get("unit_exponent"), int)):
                p.append(f"{w}.match: expected 'physical_max': [x, y] and 'unit_exponent'")
        elif cls == "size":
            for d in ("width_mm", "height_mm"):
                v = e.get(d)
                if not (isinstance(v, (int, float)) and v > 0):
                    p.append(f"{w}.{d}: expected a positive number of millimetres")
        key = (cls, tuple(sorted(vids)) if isinstance(vids, list) else vids, m.get("product_id"), rid)
        if key in seen:
            p.append(f"{w}: collides with quirk {seen[key]} (same class, ids and report id)")
        seen[key] = qid
    return p


def _check_report_spec(r: Any) -> list[str]:
    p: list[str] = []
    if not isinstance(r, dict):
        return ["expected an object"]
    if not (isinstance(r.get("report_id"), int) and 1 <= r["report_id"] <= 255):
        p.append("report_id: expected 1..255")
    length = r.get("report_length")
    if not (isinstance(length, int) and length >= 2):
        p.append("report_length: expected an int >= 2")
        length = 10**6
    fields = r.get("fields")
    if not isinstance(fields, dict) or "x" not in fields or "y" not in fields:
        return p + ["fields: expected an object with at least x and y"]
    for name, f in fields.items():
        if name not in _FIELDS:
            p.append(f"fields.{name}: unknown field")
        elif not (isinstance(f, dict) and isinstance(f.get("bit"), int) and isinstance(f.get("size"), int) and 1 <= f["size"] <= 32 and f["bit"] >= 8):
            p.append(f"fields.{name}: expected {{'bit': >= 8, 'size': 1..32}}")
        elif (f["bit"] + f["size"] + 7) // 8 > length:
            p.append(f"fields.{name}: ends past the report length {length}")
    for k in ("max_x", "max_y"):
        if not (isinstance(r.get(k), int) and r[k] > 0):
            p.append(f"{k}: expected a positive int")
    return p


@lru_cache(maxsize=4)
def _load(path: str) -> tuple[Quirk, ...]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ProfileError(f"{path}: cannot read tablet quirks ({exc})") from None
    problems = validate_quirks(doc)
    if problems:
        raise ProfileError(f"{path}: {len(problems)} problem(s): " + "; ".join(problems[:10]))
    return tuple(
        Quirk(e["id"], e["class"], tuple(e["models"]), dict(e["match"]), e, e["source"]) for e in doc["quirks"]
    )


def load_quirks(path: str | Path | None = None) -> list[Quirk]:
    """Load and validate a quirks file (the shipped one by default).

    Raises
    ------
    ProfileError
        Unreadable, not JSON, or not well formed (the message lists the problems).
    """
    return list(_load(str(path or QUIRKS_PATH)))


def layout_from_spec(spec: dict[str, Any], *, source: str) -> PenLayout:
    """A :class:`PenLayout` from an ``extra_report`` byte layout (bits, sizes, maxima, size in mm).

    Raises
    ------
    ReportError
        The spec is not well formed (see :func:`validate_quirks`).
    """
    problems = _check_report_spec(spec)
    if problems:
        raise ReportError(f"{source}: " + "; ".join(problems))
    mx, my = float(spec["max_x"]), float(spec["max_y"])
    mm = "width_mm" in spec and "height_mm" in spec
    sx = spec["width_mm"] / mx if mm else 1.0
    sy = spec["height_mm"] / my if mm else 1.0
    bfs: dict[str, BitField] = {}
    for name, f in spec["fields"].items():
        size, signed = int(f["size"]), bool(f.get("signed", False))
        lmin, lmax = (-(1 << (size - 1)), (1 << (size - 1)) - 1) if signed else (0, (1 << size) - 1)
        scale = 1.0
        if name == "x":
            scale, lmax = sx, int(mx)
        elif name == "y":
            scale, lmax = sy, int(my)
        elif name == "pressure" and spec.get("max_pressure"):
            scale, lmax = 1.0 / float(spec["max_pressure"]), int(spec["max_pressure"])
        bfs[name] = BitField(int(f["bit"]), size, signed, scale, 0.0, f.get("equals"), lmin, lmax, bool(f.get("big_endian", False)))
    return PenLayout(
        report_id=int(spec["report_id"]),
        report_length=int(spec["report_length"]),
        units="mm" if mm else "counts",
        width=float(spec["width_mm"]) if mm else mx,
        height=float(spec["height_mm"]) if mm else my,
        source=source,
        max_pressure_count=int(spec.get("max_pressure", 0)),
        size_source=source if mm else "",
        tilt_units="degrees",
        **bfs,
    )


def _absolute_layout(desc: ReportDescriptor, rid: int, buttons: dict[str, int], source: str) -> PenLayout | None:
    """The pen layout of a mouse-filed absolute report (KYE report 9), or None if the report is not like that."""
    rep = desc.input_reports.get(rid)
    if rep is None:
        return None
    um = usage_map(rep)
    if GD_X not in um or GD_Y not in um or um[GD_X][0].is_relative:
        return None
    try:
        base = layout_from_report(rep, source=source) if DIG_IN_RANGE in um else None
    except ReportError:
        base = None
    fx, ix = um[GD_X]
    fy, iy = um[GD_Y]

    def bit(f: Any, i: int) -> BitField:
        return BitField(f.element_offset(i), f.bit_size, f.signed, 1.0, 0.0, None, f.logical_min, f.logical_max)

    kw: dict[str, BitField] = {}
    for state, number in buttons.items():
        u = (PAGE_BUTTON << 16) | int(number)
        if u in um:
            kw[state] = bit(*um[u])
    if DIG_IN_RANGE in um:
        kw["in_range"] = bit(*um[DIG_IN_RANGE])
    if base is not None:
        return replace(base, tip=kw.get("tip", base.tip), barrel=kw.get("barrel", base.barrel),
                       secondary_barrel=kw.get("secondary_barrel", base.secondary_barrel), source=source)
    return PenLayout(rid, rep.byte_length, bit(fx, ix), bit(fy, iy), units="counts",
                     width=float(fx.logical_max - fx.logical_min), height=float(fy.logical_max - fy.logical_min), source=source, **kw)


def _constant_at(desc: ReportDescriptor, rid: int, bit: int) -> bool:
    rep = desc.input_reports.get(rid)
    if rep is None:
        return False
    return any(f.is_constant and f.bit_offset <= bit < f.bit_offset + f.bit_length for f in rep.fields)


def apply_quirks(
    desc: ReportDescriptor,
    layouts: Sequence[PenLayout],
    vendor_id: int,
    product_id: int,
    *,
    quirks: Sequence[Quirk] | None = None,
) -> tuple[list[PenLayout], list[Quirk]]:
    """Correct a descriptor's pen layouts with the quirk entries that match the device.

    Parameters
    ----------
    desc : ReportDescriptor
        The interface's parsed descriptor.
    layouts : sequence of PenLayout
        What :func:`~capture.hid.layout.layouts_from_descriptor` found (may be empty).
    vendor_id, product_id : int
        The device's ids.
    quirks : sequence of Quirk, optional
        Default: the shipped ``quirks.json``.

    Returns
    -------
    (list of PenLayout, list of Quirk)
        The layouts (added ones included; richest first) and the entries
        applied.  Layouts without a matching entry are returned unchanged.
    """
    qs = [q for q in (quirks if quirks is not None else load_quirks()) if q.matches_device(vendor_id, product_id)]
    lays = list(layouts)
    applied: list[Quirk] = []
    if not qs:
        return lays, applied

    def mark(lay: PenLayout, q: Quirk) -> PenLayout:
        return replace(lay, quirks=lay.quirks + (q.id,))

    for q in qs:  # layouts the descriptor does not give
        rid = q.match.get("report_id")
        if q.cls == "extra_report":
            spec = q.params["report"]
            if spec["report_id"] in desc.input_reports or any(l.report_id == spec["report_id"] for l in lays):
                continue
            lays.append(mark(layout_from_spec(spec, source=f"quirk {q.id}"), q))
            applied.append(q)
        elif q.cls == "absolute_report" and not any(l.report_id == rid for l in lays):
            lay = _absolute_layout(desc, int(rid), q.params["buttons"], f"quirk {q.id} (descriptor report {rid})")
            if lay is not None:
                lays.append(mark(lay, q))
                applied.append(q)
    out: list[PenLayout] = []
    for lay in lays:
        for q in qs:
            rid = q.match.get("report_id")
            if rid is not None and rid != lay.report_id:
                continue
            if q.cls == "in_range_bit":
                m = q.match
                if lay.in_range is None or lay.in_range.bit_offset != m.get("in_range_bit", lay.in_range.bit_offset):
                    continue
                if "padding_bit" in m and not _constant_at(desc, lay.report_id, int(m["padding_bit"])):
                    continue
                ir = q.params["in_range"]
                new_ir = BitField(int(ir["bit"]), int(ir["size"]), False, 1.0, 0.0, ir.get("equals"), 0, (1 << int(ir["size"])) - 1)
                extra = dict(lay.extra)
                det = q.params.get("detect")
                if det:  # the decoder tells the two readings apart on the stream itself
                    extra["in_range_detect"] = {
                        "declared": lay.in_range,
                        "quirk": new_ir,
                        "marker_bit": int(det["marker_bit"]),
                        "tip_bit": int(det["tip_bit"]),
                        "id": q.id,
                    }
                lay = mark(replace(lay, in_range=new_ir, extra=extra), q)
            elif q.cls == "byte_order":
                bf = getattr(lay, q.params["field"])
                if bf is None or bf.bit_offset % 8 or bf.bit_size % 8:
                    continue
                lay = mark(replace(lay, **{q.params["field"]: replace(bf, big_endian=True)}), q)
            elif q.cls == "logical_max":
                name, top = q.params["field"], int(q.params["logical_max"])
                bf = getattr(lay, name)
                if bf is None or top <= bf.logical_max:
                    continue
                if name == "pressure":
                    span = max(top - bf.logical_min, 1)
                    lay = replace(lay, pressure=replace(bf, scale=1.0 / span, offset=-bf.logical_min / span, logical_max=top), max_pressure_count=top)
                else:
                    lay = replace(lay, **{name: replace(bf, logical_max=top)})
                lay = mark(lay, q)
            elif q.cls == "physical_placeholder" and lay.units == "mm":
                rep = desc.input_reports.get(lay.report_id)
                um = usage_map(rep) if rep is not None else {}
                if GD_X not in um or GD_Y not in um:
                    continue
                fx, fy = um[GD_X][0], um[GD_Y][0]
                if [fx.physical_max, fy.physical_max] != q.match["physical_max"] or fx.unit_exponent != q.match["unit_exponent"]:
                    continue
                lay = mark(replace(
                    lay,
                    x=replace(lay.x, scale=1.0, offset=0.0),
                    y=replace(lay.y, scale=1.0, offset=0.0),
                    units="counts",
                    width=float(lay.x.logical_max - lay.x.logical_min),
                    height=float(lay.y.logical_max - lay.y.logical_min),
                    size_source="",
                ), q)
            elif q.cls == "size" and lay.units != "mm":
                lay = mark(lay.with_size(float(q.params["width_mm"]), float(q.params["height_mm"]), f"quirk {q.id}: {q.source}"), q)
            else:
                continue
            if q not in applied:
                applied.append(q)
        out.append(lay)
    # what the tablet is known to send first (a report added by a quirk), then the richest
    added = {q.params["report"]["report_id"] if q.cls == "extra_report" else q.match.get("report_id") for q in applied
             if q.cls in ("extra_report", "absolute_report")}
    out.sort(key=lambda l: (l.report_id not in added, l.pressure is None, l.tilt_x is None, l.units != "mm"))
    return out, applied


def resolve_layouts(
    desc: ReportDescriptor,
    vendor_id: int,
    product_id: int,
    *,
    profile: Any = None,
    quirks: Sequence[Quirk] | None = None,
) -> tuple[list[PenLayout], list[Quirk]]:
    """The pen layouts of an interface: its descriptor's, corrected by quirks, sized from a profile where still in counts.

    Parameters
    ----------
    desc : ReportDescriptor
    vendor_id, product_id : int
    profile : capture.hid.profiles.Profile, optional
        A matching profile; its ``width_mm``/``height_mm`` (OpenTabletDriver's
        figures) size layouts that neither the descriptor nor a quirk sizes.
        Profiles of ids shared by many models carry no size and change nothing.
    quirks : sequence of Quirk, optional

    Returns
    -------
    (list of PenLayout, list of Quirk)
    """
    lays, applied = apply_quirks(desc, layouts_from_descriptor(desc), vendor_id, product_id, quirks=quirks)
    if profile is not None and "width_mm" in profile.figures and "height_mm" in profile.figures:
        src = f"profile {profile.id}: {profile.sources.get('width_mm', '')}"
        lays = [l.with_size(profile.figures["width_mm"], profile.figures["height_mm"], src) if l.units != "mm" else l for l in lays]
    return lays, applied


__all__ = ["Quirk", "CLASSES", "QUIRKS_PATH", "load_quirks", "validate_quirks", "apply_quirks", "resolve_layouts", "layout_from_spec"]
