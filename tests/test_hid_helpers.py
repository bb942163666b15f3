"""Shared helpers (no tests) for the HID tablet tests: fixture paths and the hidrd listing reader.

The fixtures in ``tests/fixtures/tablets/`` are copies (see PROVENANCE.txt there);
the tests never read ``shared/data``.
"""

from __future__ import annotations

import gzip
import json
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

FIXTURES = Path(__file__).parent / "fixtures" / "tablets"
DESCRIPTORS = FIXTURES / "descriptors"
CAPTURES = FIXTURES / "captures"
OTD = FIXTURES / "otd-configurations"


def descriptor_files() -> list[Path]:
    """Every real descriptor fixture (``*.hid.bin``), sorted."""
    return sorted(DESCRIPTORS.rglob("*.hid.bin"))


def rel(path: Path) -> str:
    """A descriptor's path relative to the descriptor folder (the listing key)."""
    return path.relative_to(DESCRIPTORS).as_posix()


def ids_of(path: Path) -> tuple[int, int]:
    """(vendor id, product id) from a name ``0003_VVVV_PPPP.NNNN.hid.bin`` (sysfs's ``:`` made ``_``)."""
    _, v, p = path.name.split(".")[0].split("_")
    return int(v, 16), int(p, 16)


@lru_cache(maxsize=1)
def listings() -> dict[str, str]:
    """hidrd-convert listings by descriptor path (see PROVENANCE.txt)."""
    with gzip.open(FIXTURES / "hidrd-listings.json.gz", "rt", encoding="utf-8") as fh:
        return json.load(fh)


_FLAG_NAMES = {
    "Constant": 1,
    "Variable": 2,
    "Relative": 4,
    "Wrap": 8,
    "Non Linear": 16,
    "No Preferred": 32,
    "Null State": 64,
    "Volatile": 128,
    "Buffered Bytes": 256,
}


@dataclass
class ListedMain:
    """One Input/Output/Feature item as the hidrd listing states it."""

    kind: str
    report_id: int
    size: int
    count: int
    flags: int
    logical_min: int
    logical_max: int
    unit_exponent_nibble: int
    usages: list[int]  # usage ids (low 16 bits) of explicit Usage items
    ranges: list[tuple[int, int]]
    line: int


def _hex_or_comment(arg: str, comment: str) -> int | None:
    m = re.fullmatch(r"([0-9A-Fa-f]+)h", arg.strip())
    if m:
        return int(m.group(1), 16)
    m = re.search(r"\(([0-9A-Fa-f]+)h", comment)
    if m:
        return int(m.group(1), 16)
    if arg.strip() == "None":
        return 0
    return None


def listed_mains(text: str) -> list[ListedMain]:
    """Interpret a hidrd-convert listing: one entry per non-empty main data item.

    A tiny independent state machine over hidrd's text (globals, push/pop,
    locals); it never sees the descriptor bytes.
    """
    g = {"report_id": 0, "size": 0, "count": 0, "lmin": 0, "lmax": 0, "uexp": 0}
    stack: list[dict] = []
    usages: list[int] = []
    ranges: list[tuple[int, int]] = []
    umin: int | None = None
    out: list[ListedMain] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        code, _, comment = raw.partition(";")
        code = code.strip().rstrip(",").strip()
        if not code:
            continue
        m = re.fullmatch(r"([A-Za-z ]+?)\s*(?:\((.*)\))?", code)
        if not m:
            continue
        name, arg = m.group(1), m.group(2) or ""
        if name == "Report ID":
            g["report_id"] = int(arg)
        elif name == "Report Size":
            g["size"] = int(arg)
        elif name == "Report Count":
            g["count"] = int(arg)
        elif name == "Logical Minimum":
            g["lmin"] = int(arg)
        elif name == "Logical Maximum":
            g["lmax"] = int(arg)
        elif name == "Unit Exponent":
            g["uexp"] = int(arg)
        elif name == "Push":
            stack.append(dict(g))
        elif name == "Pop":
            g = stack.pop()
        elif name == "Usage":
            u = _hex_or_comment(arg, comment)
            usages.append(-1 if u is None else u & 0xFFFF)
        elif name == "Usage Minimum":
            umin = _hex_or_comment(arg, comment)
        elif name == "Usage Maximum":
            umax = _hex_or_comment(arg, comment)
            if umin is not None and umax is not None:
                ranges.append((umin & 0xFFFF, umax & 0xFFFF))
            umin = None
        elif name in ("Input", "Output", "Feature"):
            flags = sum(_FLAG_NAMES[f.strip()] for f in arg.split(",") if f.strip())
            if g["size"] and g["count"]:
                out.append(
                    ListedMain(name.lower(), g["report_id"], g["size"], g["count"], flags, g["lmin"], g["lmax"], g["uexp"], usages, ranges, lineno)
                )
            usages, ranges, umin = [], [], None
        elif name in ("Collection", "End Collection"):
            usages, ranges, umin = [], [], None
    return out
