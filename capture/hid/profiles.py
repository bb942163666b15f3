"""Known tablets as data: ``profiles.json`` and its loader.

A profile is keyed by vendor/product id, and where ids are shared, by
interface number, input report length and USB strings (``match``).  It
gives a byte layout (a named entry of ``layouts``, or ``"descriptor"``:
the device's own report descriptor describes the pen), the physical size,
maxima, and the init report that switches the tablet to its native mode.
Every figure is ``{"value": ..., "source": "where it came from"}``.

:func:`validate_profiles` checks a document is well formed and that no two
profiles collide (same ids and same match keys); the test suite runs it on
the shipped file.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from capture.hid.errors import ProfileError
from capture.hid.layout import BitField, PenLayout
from capture.hid.vendor import VENDOR_LAYOUTS, VendorPenDecoder, VendorScale

PROFILES_PATH = Path(__file__).with_name("profiles.json")
_FIGURES = ("width_mm", "height_mm", "max_x", "max_y", "max_pressure", "nominal_rate")
_FIELD_NAMES = ("x", "y", "pressure", "tilt_x", "tilt_y") + PenLayout.STATE_NAMES
_MATCH_KEYS = ("interface", "report_length", "strings")


@dataclass(frozen=True)
class Profile:
    """One known tablet (see the module docstring).

    Attributes
    ----------
    id, name : str
    vendor_id, product_id : int
    match : dict
        Extra keys: ``interface`` (int), ``report_length`` (int), ``strings``
        (USB string name -> regular expression).
    layout_name : str
        ``"descriptor"`` or a key of the file's ``layouts``: a bit-field
        layout (``fields``) or a vendor decoder of :mod:`capture.hid.vendor`
        (``decoder``).  A layout is used on an interface whose own
        descriptor describes no pen (after the init report, if any).
    figures : dict of str to float
        Values of ``width_mm``, ``height_mm``, ``max_x``, ``max_y``,
        ``max_pressure``, ``nominal_rate`` where given.
    sources : dict of str to str
        Where each figure came from.
    init_report : (str, bytes) or None
        (``"feature"`` or ``"output"``, bytes): the report that switches the
        tablet to the layout's native mode, sent on every open.
    init_string : int or None
        Index of a USB string descriptor to read on every open instead (what
        switches Huion / Gaomon tablets to their native mode).
    raw : dict
        The entry as stored.
    """

    id: str
    name: str
    vendor_id: int
    product_id: int
    match: dict[str, Any]
    layout_name: str
    figures: dict[str, float]
    sources: dict[str, str]
    init_report: tuple[str, bytes] | None
    raw: dict[str, Any]
    layout_spec: dict[str, Any] | None = None
    init_string: int | None = None

    def matches(self, interface: int | None = None, report_length: int | None = None, strings: dict[str, str] | None = None) -> bool:
        """Whether a device with these properties is this profile (unknown properties match)."""
        m = self.match
        if "interface" in m and interface is not None and m["interface"] != interface:
            return False
        if "report_length" in m and report_length is not None and m["report_length"] != report_length:
            return False
        for key, rx in (m.get("strings") or {}).items():
            if strings is None or key not in strings:
                continue
            if not re.search(rx, strings[key] or ""):
                return False
        return True

    @property
    def layout_verified(self) -> str:
        """What the layout was checked against (``"real capture"``, ``"real bytes: ..."``, ``"partial: ..."``); "" if nothing."""
        return str((self.layout_spec or {}).get("verified", ""))

    def vendor_decoder(self, *, allow_padding: bool = False) -> VendorPenDecoder | None:
        """A decoder for a vendor-decoder layout (``"decoder"`` in the layout), else None.

        Raises
        ------
        ProfileError
            The profile lacks the figures that give millimetres and pressure.
        """
        spec = self.layout_spec
        if spec is None or "decoder" not in spec:
            return None
        fig = self.figures
        try:
            scale = VendorScale(fig["width_mm"], fig["height_mm"], fig["max_x"], fig["max_y"], fig["max_pressure"])
        except (KeyError, ValueError) as exc:
            raise ProfileError(f"profile {self.id}: layout {self.layout_name} needs width_mm, height_mm, max_x, max_y, max_pressure ({exc})") from None
        return VendorPenDecoder(spec["decoder"], scale, source=f"profile {self.id}", allow_padding=allow_padding)

    def pen_layout(self) -> PenLayout | None:
        """The byte layout as a :class:`PenLayout`, None for ``"descriptor"`` and vendor-decoder layouts."""
        if self.layout_spec is None or "fields" not in self.layout_spec:
            return None
        spec = self.layout_spec
        fig = self.figures
        bfs: dict[str, BitField] = {}
        for name, f in spec["fields"].items():
            size = int(f["size"])
            lmax = (1 << size) - 1 if not f.get("signed") else (1 << (size - 1)) - 1
            lmin = 0 if not f.get("signed") else -(1 << (size - 1))
            scale = 1.0
            if name == "x" and "width_mm" in fig and "max_x" in fig:
                scale, lmax = fig["width_mm"] / fig["max_x"], int(fig["max_x"])
            elif name == "y" and "height_mm" in fig and "max_y" in fig:
                scale, lmax = fig["height_mm"] / fig["max_y"], int(fig["max_y"])
            elif name == "pressure" and "max_pressure" in fig:
                scale, lmax = 1.0 / fig["max_pressure"], int(fig["max_pressure"])
            bfs[name] = BitField(int(f["bit"]), size, bool(f.get("signed", False)), scale, 0.0, f.get("equals"), lmin, lmax)
        units = "mm" if "width_mm" in fig and "height_mm" in fig else "counts"
        return PenLayout(
            report_id=int(spec["report_id"]),
            report_length=int(spec["report_length"]),
            units=units,
            width=float(fig.get("width_mm", fig.get("max_x", 0.0))),
            height=float(fig.get("height_mm", fig.get("max_y", 0.0))),
            source=f"profile {self.id}",
            max_pressure_count=int(fig.get("max_pressure", 0)),
            **bfs,
        )


def _hex_id(v: Any, where: str, problems: list[str]) -> int:
    if not isinstance(v, str) or not re.fullmatch(r"[0-9a-f]{4}", v):
        problems.append(f"{where}: expected 4 lower-case hex digits, got {v!r}")
        return -1
    return int(v, 16)


def validate_profiles(doc: Any) -> list[str]:
    """Every problem of a profiles document (empty list: well formed, no collisions).

    Checks: the header; each layout's fields (bit, size 1..32, known names,
    x and y present, inside the report length); each profile's ids,
    layout reference, figures (``{value, source}`` with a positive number
    and a non-empty source), init report hex; and that no two profiles have
    the same vendor/product id with the same match keys.
    """
    p: list[str] = []
    if not isinstance(doc, dict) or doc.get("format") != "perftime-tablet-profiles" or doc.get("version") != 1:
        return ["header: expected {'format': 'perftime-tablet-profiles', 'version': 1, ...}"]
    layouts = doc.get("layouts", {})
    for lname, spec in layouts.items():
        w = f"layouts.{lname}"
        if isinstance(spec, dict) and "decoder" in spec:
            if not spec.get("source"):
                p.append(f"{w}: no 'source' saying where the layout comes from")
            if not spec.get("verified"):
                p.append(f"{w}: no 'verified' saying what the decoder was checked against")
            dec = VENDOR_LAYOUTS.get(spec["decoder"])
            if dec is None:
                p.append(f"{w}.decoder: {spec['decoder']!r} is not one of {', '.join(VENDOR_LAYOUTS)}")
            elif (spec.get("report_id"), spec.get("report_length")) != (dec.report_id, dec.report_length):
                p.append(f"{w}: report_id/report_length must be the decoder's {dec.report_id}/{dec.report_length}")
            continue
        if not isinstance(spec, dict) or not isinstance(spec.get("fields"), dict):
            p.append(f"{w}: expected an object with 'fields' or 'decoder'")
            continue
        if not spec.get("source"):
            p.append(f"{w}: no 'source' saying where the layout comes from")
        length = spec.get("report_length")
        if not isinstance(length, int) or length < 1:
            p.append(f"{w}.report_length: expected a positive int")
            length = 10**9
        if not isinstance(spec.get("report_id"), int) or not 0 <= spec["report_id"] <= 255:
            p.append(f"{w}.report_id: expected 0..255")
        for need in ("x", "y"):
            if need not in spec["fields"]:
                p.append(f"{w}.fields: '{need}' missing")
        for fname, f in spec["fields"].items():
            fw = f"{w}.fields.{fname}"
            if fname not in _FIELD_NAMES:
                p.append(f"{fw}: unknown field (expected one of {', '.join(_FIELD_NAMES)})")
            if not isinstance(f, dict) or not isinstance(f.get("bit"), int) or not isinstance(f.get("size"), int):
                p.append(f"{fw}: expected {{'bit': int, 'size': int}}")
                continue
            if not 1 <= f["size"] <= 32 or f["bit"] < 0:
                p.append(f"{fw}: size must be 1..32 and bit non-negative")
            elif (f["bit"] + f["size"] + 7) // 8 > length:
                p.append(f"{fw}: ends past the report length {length}")
    seen: dict[tuple, str] = {}
    ids: set[str] = set()
    for k, e in enumerate(doc.get("profiles", [])):
        w = f"profiles[{k}]"
        if not isinstance(e, dict):
            p.append(f"{w}: expected an object")
            continue
        pid_ = e.get("id")
        if not pid_ or pid_ in ids:
            p.append(f"{w}: missing or duplicate id {pid_!r}")
        ids.add(pid_)
        w = f"profile {pid_}"
        if not e.get("name"):
            p.append(f"{w}: no name")
        vid = _hex_id(e.get("vendor_id"), f"{w}.vendor_id", p)
        pid = _hex_id(e.get("product_id"), f"{w}.product_id", p)
        lay = e.get("layout")
        if lay != "descriptor" and lay not in layouts:
            p.append(f"{w}.layout: {lay!r} is neither 'descriptor' nor a key of layouts")
        if lay != "descriptor" and not ("width_mm" in e and "max_x" in e) and lay in layouts:
            p.append(f"{w}: a byte layout needs width_mm/height_mm and max_x/max_y to give millimetres")
        if lay in layouts and isinstance(layouts[lay], dict) and "decoder" in layouts[lay]:
            missing = [k for k in ("width_mm", "height_mm", "max_x", "max_y", "max_pressure") if k not in e]
            if missing:
                p.append(f"{w}: the vendor layout {lay} needs {', '.join(missing)}")
        for fig in _FIGURES:
            if fig in e:
                v = e[fig]
                if not isinstance(v, dict) or not isinstance(v.get("value"), (int, float)) or not v["value"] > 0 or not v.get("source"):
                    p.append(f"{w}.{fig}: expected {{'value': positive number, 'source': non-empty text}}, got {v!r}")
        init = e.get("init_report")
        if init is not None:
            try:
                ok = init["kind"] in ("feature", "output") and len(bytes.fromhex(init["hex"])) > 0 and bool(init.get("source"))
            except (KeyError, TypeError, ValueError):
                ok = False
            if not ok:
                p.append(f"{w}.init_report: expected {{'kind': 'feature'|'output', 'hex': bytes, 'source': text}}")
        ins = e.get("init_string")
        if ins is not None:
            if not (isinstance(ins, dict) and isinstance(ins.get("index"), int) and 1 <= ins["index"] <= 255 and ins.get("source")):
                p.append(f"{w}.init_string: expected {{'index': 1..255, 'source': text}}")
            elif init is not None:
                p.append(f"{w}: give init_report or init_string, not both")
        m = e.get("match", {})
        if not isinstance(m, dict) or any(key not in _MATCH_KEYS for key in m):
            p.append(f"{w}.match: expected an object with keys from {', '.join(_MATCH_KEYS)}")
            m = {}
        for c in e.get("otd", []):
            if not c.get("agrees_with_descriptor") and not c.get("explanation"):
                p.append(f"{w}.otd {c.get('config')}: maxima disagree with the descriptor and no explanation is given")
        key = (vid, pid, m.get("interface"), m.get("report_length"), tuple(sorted((m.get("strings") or {}).items())))
        if key in seen:
            p.append(f"{w}: collides with profile {seen[key]} (same ids and match keys {m!r})")
        seen[key] = pid_
    return p


def _profile(e: dict[str, Any], layouts: dict[str, Any]) -> Profile:
    init = e.get("init_report")
    return Profile(
        id=e["id"],
        name=e["name"],
        vendor_id=int(e["vendor_id"], 16),
        product_id=int(e["product_id"], 16),
        match=dict(e.get("match", {})),
        layout_name=e["layout"],
        figures={k: float(e[k]["value"]) for k in _FIGURES if k in e},
        sources={k: e[k]["source"] for k in _FIGURES if k in e},
        init_report=(init["kind"], bytes.fromhex(init["hex"])) if init else None,
        raw=e,
        layout_spec=layouts.get(e["layout"]) if e["layout"] != "descriptor" else None,
        init_string=int(e["init_string"]["index"]) if e.get("init_string") else None,
    )


def load_profiles(path: str | Path | None = None) -> list[Profile]:
    """Load and validate a profiles file (the shipped one by default).

    Raises
    ------
    ProfileError
        Unreadable, not JSON, or not well formed (the message lists the problems).
    """
    return list(_load(str(path or PROFILES_PATH)))


@lru_cache(maxsize=4)
def _load(path: str) -> tuple[Profile, ...]:
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ProfileError(f"{path}: cannot read tablet profiles ({exc})") from None
    problems = validate_profiles(doc)
    if problems:
        raise ProfileError(f"{path}: {len(problems)} problem(s): " + "; ".join(problems[:10]))
    return tuple(_profile(e, doc.get("layouts", {})) for e in doc["profiles"])


def find_profile(
    vendor_id: int,
    product_id: int,
    *,
    interface: int | None = None,
    report_length: int | None = None,
    strings: dict[str, str] | None = None,
    profiles: list[Profile] | None = None,
) -> Profile | None:
    """The profile of a device, or None.  The most specific matching entry wins."""
    cands = [
        p
        for p in (profiles if profiles is not None else load_profiles())
        if p.vendor_id == vendor_id and p.product_id == product_id and p.matches(interface, report_length, strings)
    ]
    if not cands:
        return None
    return max(cands, key=lambda p: len(p.match))


__all__ = ["Profile", "load_profiles", "find_profile", "validate_profiles", "PROFILES_PATH"]
