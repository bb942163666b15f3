"""``perftime retime --taps``, ``--ease`` and ``--with``: the command-line side of :mod:`retime.taps`,
:mod:`retime.ease` and the channel targets of :mod:`retime.scene`.

Kept apart from :mod:`perftime.cmd_retime` so that command only gains a
few hook lines: :func:`add_arguments` in its ``register``, :func:`run_taps`
at the top of its ``run``, :func:`resolve_target` where it picks the target
and :func:`ease_result` after its retiming.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from perftime.cli import UserError
from retime.ease import EaseResult
from retime.retime import RetimeResult


def add_with_argument(p: argparse.ArgumentParser) -> None:
    """``--with CHANNEL`` (repeatable): channels retimed with the target."""
    p.add_argument("--with", dest="with_channels", action="append", default=[], metavar="CHANNEL",
                   help="also retime this channel with the target: NODE:PATH (translation, rotation, scale, weights) "
                        "or a KHR_animation_pointer such as /materials/0/pbrMetallicRoughness/baseColorFactor; it "
                        "must be keyed only at the target's key times (e.g. a colour keyed with the motion); "
                        "repeatable")


def resolve_target(scene, animation, args: argparse.Namespace):
    """The :class:`retime.scene.Target` that ``--target`` and ``--with`` name.

    Without ``--target``: the node that moves the most, or, when the
    animation moves no node (morph weights or a material only), its first
    channel's values.
    """
    from retime.retime import choose_target, parse_target
    from retime.scene import ChannelRef, Target, parse_channel_spec

    follow = list(getattr(args, "with_channels", None) or [])
    if getattr(args, "target", None):
        return parse_target(scene, args.target, follow)
    refs = tuple(parse_channel_spec(scene, f, "--with") for f in follow)
    if not any(c.spatial for c in animation.channels):
        c = animation.channels[0]
        ref = ChannelRef(c.node, c.path)
        return Target(ref.node, channel=ref, follow=refs)
    t = choose_target(scene, animation)
    return Target(t.node, t.offset, follow=refs)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``--taps [keys|features]``, ``--tap-buttons MASK``, ``--ease``, ``--ease-window S``, ``--with CHANNEL``."""
    add_with_argument(p)
    p.add_argument("--taps", nargs="?", const="keys", default=None, choices=["keys", "features"],
                   help="PERFORMANCE holds taps, not a stroke: a CSV with a column t (one tap per line, seconds), "
                        "or a recording whose button presses are the taps; one tap per key time of the target "
                        "('keys', the default) or per feature of its path in the view ('features': start, x/y "
                        "turning points, end); keys land on the taps exactly, the first on its own time or --start")
    p.add_argument("--tap-buttons", type=lambda s: int(s, 0), default=1, metavar="MASK",
                   help="with --taps and a recording: which buttons tap (bitmask; default 1, the primary button "
                        "or pen tip)")
    p.add_argument("--ease", action="store_true",
                   help="after retiming, set each key's Bezier handle time offsets so the speed entering and "
                        "leaving it follows the performance's speed there (path unchanged); glTF CUBICSPLINE keys "
                        "written to glTF ease by exact segment splits (a key inserted where the take's speed asks, "
                        "in every channel keyed with them); LINEAR and STEP keys cannot ease and stay as they are")
    p.add_argument("--ease-window", type=float, default=None, metavar="SECONDS",
                   help="with --ease: how long a stretch of the take on each side of a key gives its speed "
                        "(default 0.03)")


# ----------------------------------------------------------------------------- taps
def read_taps(path: Path, buttons: int = 1) -> tuple[np.ndarray, str]:
    """Tap times from a file.

    Parameters
    ----------
    path : Path
        A CSV whose header has a column ``t`` (seconds, one tap per row;
        ``#`` lines are comments); a CSV export of a recording with a
        ``buttons`` column; or a native recording (``perftime record``).
        For the last two, a tap is a sample at which a button of
        ``buttons`` goes down, and times are scaled back to full speed.
    buttons : int
        Bitmask of the buttons that tap.

    Returns
    -------
    taps : ndarray, shape (k,)
        Seconds, as in the file (not checked for order).
    source : str
        ``"t column"`` or ``"button presses"``.
    """
    from replay.csvfile import read_csv_header
    from replay.native import is_native, read_recording
    from retime.taps import taps_from_buttons

    if not path.exists():
        raise UserError(f"{path}: no such taps file")
    if path.suffix.lower() != ".csv" or is_native(path):
        rec = read_recording(path)
        s = rec.samples
        taps = taps_from_buttons(s["t"], s["buttons"], buttons) * float(rec.playback_speed)
        if taps.size == 0:
            raise UserError(f"{path}: no button presses (mask {buttons:#x}) in the recording; tap with a device's "
                            "button or pen tip, or give a CSV with a column t")
        return taps, "button presses"
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: cannot read taps ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise UserError(f"{path}: empty; expected a header line 't' and one tap time per line")
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip().lower() for h in rows[0]]
    if "t" not in header:
        raise UserError(f"{path}: header {','.join(header)!r} has no column t; expected 't' and one tap per line")
    it = header.index("t")
    ib = header.index("buttons") if "buttons" in header else None
    vals, btn = [], []
    for n, row in enumerate(rows[1:], start=2):
        try:
            vals.append(float(row[it]))
            if ib is not None:
                btn.append(int(row[ib]))
        except (ValueError, IndexError):
            raise UserError(f"{path}: data line {n}: expected a number of seconds in column t"
                            + (" and an integer in buttons" if ib is not None else "")) from None
    t = np.asarray(vals, dtype=np.float64)
    if ib is not None:
        speed = float((read_csv_header(path) or {}).get("playback_speed", 1.0))
        taps = taps_from_buttons(t, np.asarray(btn), buttons) * speed
        if taps.size == 0:
            raise UserError(f"{path}: no button presses (mask {buttons:#x}) in its buttons column")
        return taps, "button presses"
    return t, "t column"


def _header(path: Path) -> dict:
    """The recording header of a taps file (a native recording or a CSV's first line), or {}."""
    from replay.csvfile import read_csv_header
    from replay.native import is_native, read_recording

    if path.suffix.lower() != ".csv" or is_native(path):
        return read_recording(path).header or {}
    return read_csv_header(path) or {}


def run_taps(args: argparse.Namespace) -> int:
    """``perftime retime SCENE TAPS --taps [keys|features]``."""
    from perftime.retime_report import print_key_table
    from perftime.outputs import Outputs
    from retime.camera import make_view, parse_viewport
    from scenefiles import load_scene, render_scene
    from retime.paths import motion_path
    from retime.camera import view_spec_for
    from retime.retime import RetimeOptions, apply_warp
    from retime.taps import tap_timing

    scene_path, taps_path, out = Path(args.scene), Path(args.performance), Path(args.output)
    for opt, bad in (("--ease", args.ease), ("--pin", args.pin), ("--plot", args.plot)):
        if bad:
            raise UserError(f"{opt} cannot be used with --taps (taps have no stroke: no speed, no path to match)")
    if getattr(args, "shift_to_zero", False):
        raise UserError("--shift-to-zero cannot be used with --taps: put the first key where you want it with --start S")
    if args.snap and not args.fps:
        raise UserError("--snap needs --fps N")
    if args.fps is not None and not args.fps > 0:
        raise UserError(f"--fps {args.fps}: expected a positive frame rate")
    outputs = Outputs([scene_path, taps_path], force=args.force)
    outputs.claim_scene("-o", out)  # and the files its format writes beside it
    if args.report:
        outputs.claim("--report", args.report)
    t0 = time.perf_counter()
    sf = load_scene(scene_path)
    outputs.add_inputs(sf.input_files())
    scene = sf.scene
    animation = scene.animation(args.animation)
    if not animation.channels:
        raise UserError(f"{scene_path}: animation {animation.name!r} has no channels")
    target = resolve_target(scene, animation, args)
    tname = target.label(scene)
    taps, source = read_taps(taps_path, args.tap_buttons)
    # the view matters for --taps features: a recording made in the studio says which it was
    from retime.performance import PerformedAgainst

    against = PerformedAgainst.from_header(_header(taps_path), str(taps_path))  # the one reader of the header
    vp = args.viewport
    if vp is None and against.viewport is not None:
        vp = f"{against.viewport[0]}x{against.viewport[1]}"
    width, height = parse_viewport(vp or "1280x720")
    view_spec = view_spec_for(target, args.view or against.view, scene)
    opts = RetimeOptions(start=args.start, fps=args.fps, snap=args.snap)

    def view_factory(world: np.ndarray):
        return make_view(scene, view_spec, world, width, height, animation)

    motion = motion_path(scene, animation, target, view_factory, opts.samples)
    tt = tap_timing(scene, animation, target, taps, args.taps, motion=motion, start=args.start,
                    gap=args.feature_gap, name=str(taps_path))
    applied = apply_warp(scene, animation, target, tt.warp, opts, motion=motion)
    files = [("-o", p, data) for p, data in render_scene(sf, applied.scene, out, applied.channels, force=args.force)]
    if args.report:
        rep = {
            "scene": str(scene_path), "taps": str(taps_path), "output": str(out), "target": tname,
            "mode": tt.mode, "source": source, "offset": tt.offset,
            "tapped": [{"old": float(a), "new": float(b)} for a, b in zip(tt.tapped, tt.taps)],
            "keys": [k.__dict__ for k in applied.keys],
            "warp": {"old": tt.warp.old.tolist(), "new": tt.warp.new.tolist()},
            "deviation": applied.deviation, "notes": applied.notes,
        }
        if tt.mode == "features":
            rep["view"] = motion.view.describe()
        files.append(("--report", Path(args.report), (json.dumps(rep, indent=2) + "\n").encode("utf-8")))
    outputs.write_all(files)
    if not args.quiet:
        print_key_table(applied)
    d = applied.deviation
    what = "key time" if tt.mode == "keys" else "feature"
    print(f"target {tname}: {len(applied.keys)} keys moved to {len(taps)} taps (one per {what}, from the {source} "
          f"of {taps_path.name}), path deviation {d['max_pixels']:.2e} px ({d['relative']:.1e} of the path's size)")
    for n in applied.notes:
        print(f"note: {n}")
    if args.report:
        print(f"report: {args.report}")
    print(f"wrote {out} in {time.perf_counter() - t0:.2f} s")
    return 0


# ----------------------------------------------------------------------------- ease
def ease_result(result, target, window: float | None = None, output: str | None = None):
    """A :class:`retime.retime.RetimeResult` with its keys eased (:func:`retime.ease.ease_animation`).

    Its scene, animation and channels are replaced by the eased ones, the
    deviation grows by the ease's (rounding), and the ease's notes and
    per-key speeds are added.  ``output`` (the file the result goes to)
    decides whether glTF ``CUBICSPLINE`` curves may ease: only when it is a
    perftime scene (``.json``), which holds 2-D handles.
    """
    from retime.ease import WINDOW, ease_animation

    w = WINDOW if window is None else float(window)
    if not (np.isfinite(w) and w > 0):
        raise UserError(f"--ease-window {window}: expected a positive number of seconds")
    from scenefiles.registry import find_format

    fmt = find_format(output) if output is not None else None
    handles_2d = fmt is not None and fmt.handles_2d  # a format that keeps free handles may reshape any curve
    e = ease_animation(result.scene, result.animation, target, result.motion.view, result.timing, result.offset,
                       window=w, keep_hermite=not handles_2d)
    dev = dict(result.deviation)
    if dev.get("measured"):
        # the ease re-parametrises the retimed curves exactly: the two deviations add up at most
        dev["max_world"] = dev["max_world"] + e.deviation["max_world"]
        dev["max_pixels"] = dev["max_pixels"] + e.deviation["max_pixels"]
        size = dev.get("path_size_world", 0.0)
        dev["relative"] = dev["max_world"] / size if size > 0 else 0.0
        dev["meaning"] = (dev.get("meaning", "") + "; plus the ease's: the retimed path at t against the eased one "
                          "when it reaches the same curve parameter")
    base = {f.name: getattr(result, f.name) for f in fields(result)}
    base.update(scene=e.scene, animation=e.animation, channels=e.channels, deviation=dev,
                notes=list(result.notes) + e.notes)
    return EasedResult(**base, ease=e)


@dataclass
class EasedResult(RetimeResult):
    """A retiming with its keys eased; its report has an ``ease`` section (per-key speeds, px/s)."""

    ease: EaseResult | None = None

    def report(self) -> dict:
        out = super().report()
        if self.ease is not None:
            out["ease"] = {
                "deviation": self.ease.deviation,
                "keys": [{k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                          for k, v in key.__dict__.items()} for key in self.ease.keys],
                "segments": [{"t0": s.t0, "t1": s.t1, "status": s.status, "handles_before": [s.a, s.c],
                              "handles_after": [s.a_new, s.c_new],
                              "cuts": [{"parameter": c[0], "old": c[1], "new": c[2]} for c in s.cuts]}
                             for s in self.ease.segments],
            }
        return out
