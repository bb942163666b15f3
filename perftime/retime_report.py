"""What ``perftime retime`` prints and reports about a retiming: the key table, the summary, the JSON report.

Shared by ``retime``, ``demo`` and the taps mode (:mod:`perftime.taps_ease`),
so none of them imports another command's module.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def print_key_table(result, file=None) -> None:
    """Every key's old and new time, one line each (``follows``: the key follows its neighbours)."""
    file = file or sys.stdout
    rows = result.keys
    w = max([len(k.channel) for k in rows] + [7])
    print(f"{'channel':<{w}}  {'key':>4}  {'old (s)':>9}  {'new (s)':>9}  {'change':>8}", file=file)
    for k in rows:
        mark = "  follows" if k.follows else ""
        print(f"{k.channel:<{w}}  {k.index:>4}  {k.old:>9.4f}  {k.new:>9.4f}  {k.new - k.old:>+8.4f}{mark}", file=file)


def print_summary(result, target_name: str, file=None) -> None:
    """One line on the retiming (keys, correspondences, take, path deviation) and its notes."""
    file = file or sys.stdout
    d = result.deviation
    n_corr = len(result.correspondence.pairs)
    print(
        f"target {target_name}: {len(result.keys)} keys moved, {n_corr} correspondences "
        f"({result.correspondence.method}), performance {result.timing.duration:.3f} s, "
        f"path deviation {d['max_pixels']:.2e} px ({d['relative']:.1e} of the path's size)",
        file=file,
    )
    for n in result.notes + result.correspondence.notes:
        print(f"note: {n}", file=file)


def report_text(result, extra: dict) -> str:
    """The JSON report of a retiming (docs/report-format.md), with ``extra`` fields added."""
    from retime.features import FeatureKind

    rep = result.report()
    for c in rep.get("correspondences", []):  # names, as anchors[].kind has, not FeatureKind codes
        if isinstance(c.get("kind"), int):
            c["kind"] = FeatureKind(c["kind"]).name.lower()
    extra = dict(extra)
    if isinstance(rep.get("performance"), dict) and "performance" in extra:  # the file joins the take's facts
        rep["performance"] = {"file": extra.pop("performance"), **rep["performance"]}
    rep.update(extra)
    return json.dumps(rep, indent=2) + "\n"


def write_report(path: Path, result, extra: dict) -> None:
    """:func:`report_text` written atomically to ``path``."""
    from atomicio import write_atomic

    write_atomic(path, report_text(result, extra))


__all__ = ["print_key_table", "print_summary", "report_text", "write_report"]
