"""Maintainer tool: regenerate the OpenTabletDriver-derived entries of ``profiles.json``.

Not imported at run time.  Usage::

    python -m capture.hid._build_profiles DESCRIPTOR_DIR OTD_CONFIG_DIR CROSSCHECK_CSV > profiles.json

It reads the real descriptors (wacom-hid-descriptors), OpenTabletDriver's
configurations and the crosscheck CSV, and writes one profile per
vendor:product id with OTD's figures, each figure naming its source, and
the comparison with what *our* descriptor parser finds.  Hand-written
entries (``"generated": false``) in the existing file are kept verbatim.
"""

from __future__ import annotations

import base64
import csv
import json
import sys
from collections import defaultdict
from pathlib import Path

from capture.hid.descriptor import parse_descriptor
from capture.hid.layout import layouts_from_descriptor
from capture.hid.vendor import VENDOR_LAYOUTS

OTD_COMMIT = "ada667ba1527869834b143aa0bf4c32ba6dee836"

#: OpenTabletDriver report parsers whose vendor-mode reports one of our vendor layouts
#: (capture/hid/vendor.py) decodes, for reports of the layout's length.  A single-model
#: profile with such a parser gets that layout: it is used on an interface whose own
#: descriptor describes no pen, after the init report.
VENDOR_PARSERS = {
    "OpenTabletDriver.Configurations.Parsers.UCLogic.UCLogicReportParser": "uclogic-v2",
    "OpenTabletDriver.Configurations.Parsers.UCLogic.UCLogicTiltReportParser": "uclogic-v2",
    "OpenTabletDriver.Configurations.Parsers.UCLogic.UCLogicV2ReportParser": "uclogic-v2",
    "OpenTabletDriver.Configurations.Parsers.XP_Pen.XP_PenReportParser": "xppen-v1",
}


def _maxima(path: Path) -> list[tuple[int, int, int, int, str]]:
    data = path.read_bytes()
    if not data:
        return []
    return [
        (l.x.logical_max, l.y.logical_max, l.max_pressure_count, l.report_length, l.units)
        for l in layouts_from_descriptor(parse_descriptor(data))
    ]


def explain(found: list[tuple[int, int, int, int, str]], mx: int, my: int, mp: int, parser: str, length: int) -> tuple[bool, str]:
    """Whether any interface's descriptor agrees with OTD's maxima, and why not if not."""
    if any((x, y, p) == (mx, my, mp) for x, y, p, _, _ in found):
        return True, ""
    short = parser.rsplit(".", 1)[-1]
    if not found:
        return False, (
            "no captured interface describes the pen in its HID descriptor (mouse or vendor-only reports); "
            f"OTD reads the vendor report with {short} ({length}-byte reports) after its init report"
        )
    parts = []
    if all(x == 32767 and y == 32767 for x, y, _, _, _ in found):
        parts.append(
            "every captured interface reports X/Y scaled to 0..32767 (HID compatibility mode); "
            f"OTD's MaxX {mx} / MaxY {my} are the native counts of the vendor report ({short}) after the init report"
        )
    else:
        x, y, p, _, _ = max(found, key=lambda f: f[0])
        if (x, y) != (mx, my):
            if abs(x - mx) <= 1 and abs(y - my) <= 1:
                parts.append(f"descriptor X/Y maxima {x}/{y} differ from OTD's {mx}/{my} by one count (inclusive vs exclusive maximum)")
            else:
                parts.append(
                    f"descriptor X/Y maxima {x}/{y} differ from OTD's {mx}/{my}: the descriptor describes the HID-mode report, "
                    f"OTD the vendor report ({short}); the model may also differ from the one OTD's entry was written for"
                )
    if not any(p == mp for _, _, p, _, _ in found):
        ps = sorted({p for _, _, p, _, _ in found})
        parts.append(f"descriptor pressure maxima {ps} vs OTD's {mp}: the compatibility report carries fewer pressure bits than the native one")
    return False, "; ".join(parts) or "maxima agree only partly"


def build(desc_dir: Path, otd_dir: Path, crosscheck: Path, keep: list[dict]) -> dict:
    rows = list(csv.DictReader(crosscheck.open()))
    found: dict[tuple[int, int], list] = defaultdict(list)
    for p in sorted(desc_dir.rglob("*.hid.bin")):
        _, v, pid = p.name.split(".")[0].replace("_", ":").split(":")
        found[(int(v, 16), int(pid, 16))].extend(_maxima(p))
    configs: dict[tuple[int, int], list[str]] = defaultdict(list)
    for r in rows:
        key = (int(r["vid"], 16), int(r["pid"], 16))
        if r["otd_config"] not in configs[key]:
            configs[key].append(r["otd_config"])
    handwritten = {(int(e["vendor_id"], 16), int(e["product_id"], 16)) for e in keep}
    out = list(keep)
    for (vid, pid), cfgs in sorted(configs.items()):
        if (vid, pid) in handwritten:
            continue
        comparisons = []
        for c in cfgs:
            j = json.loads((otd_dir / c).read_text())
            dig, pen = j["Specifications"]["Digitizer"], j["Specifications"]["Pen"]
            ident = next(i for i in j["DigitizerIdentifiers"] if i["VendorID"] == vid and i["ProductID"] == pid)
            ok, why = explain(found[(vid, pid)], dig["MaxX"], dig["MaxY"], pen["MaxPressure"], ident.get("ReportParser", ""), ident.get("InputReportLength") or 0)
            comparisons.append(
                {
                    "config": c,
                    "name": j["Name"],
                    "width_mm": dig["Width"],
                    "height_mm": dig["Height"],
                    "max_x": dig["MaxX"],
                    "max_y": dig["MaxY"],
                    "max_pressure": pen["MaxPressure"],
                    "input_report_length": ident.get("InputReportLength"),
                    "report_parser": ident.get("ReportParser"),
                    "agrees_with_descriptor": ok,
                    "explanation": why,
                }
            )
        src = f"OpenTabletDriver {OTD_COMMIT[:10]} Configurations/"
        entry: dict = {
            "id": f"{vid:04x}-{pid:04x}",
            "generated": True,
            "vendor_id": f"{vid:04x}",
            "product_id": f"{pid:04x}",
            "match": {},
            "layout": "descriptor",
        }
        if len(cfgs) == 1:
            c = comparisons[0]
            j = json.loads((otd_dir / cfgs[0]).read_text())
            ident = next(i for i in j["DigitizerIdentifiers"] if i["VendorID"] == vid and i["ProductID"] == pid)
            entry["name"] = c["name"]
            entry["width_mm"] = {"value": c["width_mm"], "source": src + cfgs[0] + " Specifications.Digitizer.Width"}
            entry["height_mm"] = {"value": c["height_mm"], "source": src + cfgs[0] + " Specifications.Digitizer.Height"}
            entry["max_x"] = {"value": c["max_x"], "source": src + cfgs[0] + " Specifications.Digitizer.MaxX (native vendor-mode counts)"}
            entry["max_y"] = {"value": c["max_y"], "source": src + cfgs[0] + " Specifications.Digitizer.MaxY (native vendor-mode counts)"}
            entry["max_pressure"] = {"value": c["max_pressure"], "source": src + cfgs[0] + " Specifications.Pen.MaxPressure"}
            for kind, key in (("feature", "FeatureInitReport"), ("output", "OutputInitReport")):
                if ident.get(key):
                    entry["init_report"] = {
                        "kind": kind,
                        "hex": base64.b64decode(ident[key][0]).hex(),
                        "source": src + cfgs[0] + f" DigitizerIdentifiers[].{key} (base64 {ident[key][0]})",
                    }
                    break
            vendor = VENDOR_PARSERS.get(ident.get("ReportParser") or "")
            fits = vendor is not None and all(c[k] <= VENDOR_LAYOUTS[vendor].max_counts[k[4:]] for k in ("max_x", "max_y"))
            if vendor is not None and fits and ident.get("InputReportLength") == VENDOR_LAYOUTS[vendor].report_length:
                strings = ident.get("InitializationStrings") or []
                if "init_report" not in entry and strings:
                    entry["init_string"] = {
                        "index": int(strings[0]),
                        "source": src + cfgs[0] + f" DigitizerIdentifiers[].InitializationStrings[0] (read USB string {strings[0]})",
                    }
                if "init_report" in entry or "init_string" in entry:
                    entry["layout"] = vendor
                    entry["layout_note"] = (
                        f"OTD reads this tablet's vendor reports with {ident['ReportParser'].rsplit('.', 1)[-1]} "
                        f"({ident['InputReportLength']}-byte reports after the init report); our {vendor} layout decodes them. "
                        "Used only on an interface whose own descriptor describes no pen."
                    )
        else:
            entry["name"] = f"shared id {vid:04x}:{pid:04x} ({len(cfgs)} models)"
            entry["shared"] = {
                "models": [c["name"] for c in comparisons],
                "note": "one vendor:product id for many models; sizes come from each tablet's own descriptor "
                "(OTD tells them apart by USB string descriptors)",
            }
        entry["otd"] = comparisons
        out.append(entry)
    return out


def main(argv: list[str]) -> int:
    desc_dir, otd_dir, crosscheck = (Path(a) for a in argv[1:4])
    here = Path(__file__).with_name("profiles.json")
    current = json.loads(here.read_text()) if here.exists() else {"profiles": [], "layouts": {}}
    keep = [e for e in current.get("profiles", []) if not e.get("generated")]
    doc = {
        "format": "perftime-tablet-profiles",
        "version": 1,
        "about": current.get("about", ""),
        "layouts": current.get("layouts", {}),
        "profiles": build(desc_dir, otd_dir, crosscheck, keep),
    }
    json.dump(doc, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
