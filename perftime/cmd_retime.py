"""``perftime retime``: a scene and a performance in, a retimed scene out."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from perftime.cli import UserError
from scenefiles.registry import suffix_list
from perftime.retime_report import print_key_table, print_summary, report_text, write_report  # noqa: F401 (cmd_demo)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "retime",
        help="retime a scene's keys to a performed timing path",
        description=(
            "Move every key of the target (and of its parents) in time so the target follows the "
            "performance's timing, adjusting tangents so its path stays exactly the same. "
            "Prints every key's old and new time."
        ),
    )
    add_retime_arguments(p)
    from perftime.taps_ease import add_arguments as add_taps_ease_arguments  # --taps, --ease

    add_taps_ease_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help=f"retimed scene to write ({suffix_list()}, a format of scenefiles.FORMATS); never an input "
                        "unless --force")
    p.add_argument("--force", action="store_true",
                   help="replace outputs that exist already (and let OUT be an input file)")
    p.add_argument("--shift-to-zero", action="store_true",
                   help="move every animation of the scene by one offset so its first key is at 0 s "
                        "(glTF refuses negative key times; some exporters write them)")
    p.add_argument("--accept-low-confidence", action="store_true",
                   help="write the result even when the take fits the path badly (drawn in another view, at "
                        "another viewport, of another path); without it such a retiming prints warning: lines, "
                        "writes nothing and exits with status 3")
    p.set_defaults(func=run)


def add_retime_arguments(p: argparse.ArgumentParser, scene_required: bool = True) -> None:
    """Arguments shared by ``retime`` and ``demo``."""
    if scene_required:
        p.add_argument("scene", metavar="SCENE", help=f"the animated scene ({suffix_list()})")
        p.add_argument("performance", metavar="PERFORMANCE",
                       help="the timing path: a CSV with a header t,x,y[,z][,pressure] (seconds, viewport pixels), "
                            "or a recording made by 'perftime record' (.perf)")
    p.add_argument("--target", metavar="TARGET", default=None,
                   help="the node whose timing was performed, a point fixed in its frame (NODE@x,y,z), or a "
                        "non-spatial channel whose values were performed: NODE:weights or a KHR_animation_pointer "
                        "such as /materials/0/pbrMetallicRoughness/baseColorFactor, optionally with [i,j,k] "
                        "(default: the node that moves the most)")
    p.add_argument("--animation", metavar="NAME", default=None, help="which animation (default: the first)")
    p.add_argument("--view", metavar="SPEC", default=None,
                   help="the view the performance was drawn in: a scene camera's name, a preset that frames the path "
                        "(front, side, top), fit (looking square-on at the plane that fits the path best) or "
                        "orbit:AZ,EL (the front view turned AZ degrees about +Y, raised EL degrees) "
                        "(default: the recording's own, else front)")
    p.add_argument("--viewport", metavar="WxH", default=None,
                   help="viewport size in pixels (default: the recording's own, else 1280x720)")
    from retime.correspondence import DEFAULT_METHOD, METHODS, methods_help

    p.add_argument("--method", choices=list(METHODS), default=DEFAULT_METHOD,
                   help="how the performance is matched to the motion path: " + methods_help()
                        + "; default: " + DEFAULT_METHOD)
    p.add_argument("--take3d", choices=["auto", "project", "match3d", "ignore"], default="auto",
                   help="how a 3-D take (x, y, z in metres in the camera's frame, e.g. the webcam wand in mode=3d) "
                        "is used: project (flatten it onto its best-fitting plane, seen from the performer's side "
                        "so it is not mirrored, and match it like a 2-D sketch in the view), match3d (match it "
                        "against the target's 3-D path: rotation, scale and shift in 3-D, never a reflection; "
                        "right for paths that fold in depth), ignore (x, y only, as a 2-D sketch in pixels); "
                        "auto (the default) is match3d when (nearly) every sample has a z, else 2-D")
    p.add_argument("--feature-gap", type=float, metavar="PX", default=None,
                   help="features closer than this many pixels are dropped (default: 3%% of the path's size on screen)")
    p.add_argument("--start", type=float, metavar="SECONDS", default=None,
                   help="new time of the first key (default: it keeps its time)")
    p.add_argument("--fps", type=float, metavar="N", default=None, help="frame rate for --snap")
    p.add_argument("--snap", action="store_true", help="put keys on frames (needs --fps), order kept")
    p.add_argument("--pin", action="append", default=[], metavar="OLD:NEW",
                   help="force a correspondence: animation time OLD (s) happens at performance time NEW "
                        "(s from its first sample); the rest of the match is recomputed around the pins, "
                        "which must keep their order on both; OLD at the first or last key moves that end "
                        "of the match on the take; repeatable")
    p.add_argument("--report", metavar="REPORT.json", default=None,
                   help="write keys, correspondences and the measured path deviation as JSON")
    p.add_argument("--plot", metavar="PICTURE.png", default=None,
                   help="draw both paths with numbered correspondences and old vs new key times")
    p.add_argument("-q", "--quiet", action="store_true", help="print no key table")


def _parse_pins(pins: list[str]) -> list[tuple[float, float]]:
    out = []
    for s in pins:
        try:
            a, b = s.split(":")
            pin = (float(a), float(b))
        except ValueError:
            raise UserError(f"--pin {s!r}: expected OLD:NEW, two times in seconds, e.g. --pin 1.5:2.1") from None
        if not all(np.isfinite(pin)):
            raise UserError(f"--pin {s!r}: both times must be finite numbers of seconds")
        if pin[1] < 0:
            raise UserError(f"--pin {s}: NEW is seconds from the take's first sample, so it cannot be negative")
        out.append(pin)
    # pins keep their order on both the animation and the take: said in the seconds the user typed
    order = sorted(range(len(out)), key=lambda i: out[i][0])
    for i, j in zip(order, order[1:]):
        (o1, n1), (o2, n2) = out[i], out[j]
        if not (o1 < o2 and n1 < n2):
            raise UserError(
                f"--pin {pins[i]} and --pin {pins[j]} cross or coincide: animation time {o1:g} s comes "
                f"{'before' if o1 < o2 else 'at'} {o2:g} s, performance time {n1:g} s "
                f"{'after' if n1 > n2 else 'at'} {n2:g} s; pins must keep their order on both")
    return out


def check_retime_options(args: argparse.Namespace) -> None:
    """Validate option values before any work (one line naming the option), and warn about ones without effect.

    Raises
    ------
    UserError
        A value out of range: ``--fps`` not positive, ``--snap`` without ``--fps``, a negative
        ``--feature-gap``, a ``--start`` that is not a finite number.
    """
    import math

    fps = args.fps
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise UserError(f"--fps {fps:g}: expected a positive frame rate, e.g. --fps 24")
    if args.snap and fps is None:
        raise UserError("--snap needs --fps N, e.g. --fps 24 --snap")
    if fps is not None and not args.snap and not getattr(args, "taps", None):
        print(f"warning: --fps {fps:g} has no effect without --snap", file=sys.stderr)
    gap = getattr(args, "feature_gap", None)
    if gap is not None and not (math.isfinite(gap) and gap >= 0):
        raise UserError(f"--feature-gap {gap:g}: expected a distance in pixels, 0 or more")
    if args.start is not None and not math.isfinite(args.start):
        raise UserError(f"--start {args.start}: expected a time in seconds")


def _pinned_correspondence(motion, performance, opts, pins):
    """Route ``--pin`` through the editing API: the match is recomputed around the pins.

    Returns the correspondence for :func:`retime.retime.retime_animation` (on ``motion``).
    """
    from retime.editing import CorrespondenceEditor
    from retime.errors import RetimeError

    ed = CorrespondenceEditor.of_performance(motion, performance, opts.method, opts.feature_gap,
                                             take3d=opts.take3d, smoothing=opts.smoothing)
    for old, new in pins:
        try:
            ed.add_times(old, new)
        except RetimeError as exc:
            raise UserError(f"--pin {old:g}:{new:g}: {exc}") from None
    return ed.correspondence


def shift_to_zero(scene) -> float:
    """Move every key of every animation by one offset so the earliest key is at 0 s (in place).

    A pure shift keeps every segment's length, so tangents and the path are
    unchanged.  Prints a note when something moved.

    Returns
    -------
    float
        The offset added to every key time, seconds (0 when the first key is at 0 s already).
    """
    times = [float(c.curve.times.min()) for a in scene.animations for c in a.channels if c.curve.n_keys]
    if not times or min(times) == 0.0:
        return 0.0
    offset = -min(times)
    for a in scene.animations:
        for c in a.channels:
            c.curve, _ = c.curve.retimed(c.curve.times + offset)
    print(f"note: --shift-to-zero: every animation moved by {offset:+.6g} s (its first key was at {-offset:.6g} s)",
          file=sys.stderr)
    return offset


def no_channels_message(scene, animation) -> str:
    """Why an animation has nothing to retime: no channels, or only channels perftime does not read."""
    unread = (scene.meta.get("unread_channels") or {}).get(animation.name) or []
    if not unread:
        return f"animation {animation.name!r} has no channels"
    pointers = [what.split(" ", 1)[1] for _, what in unread if what.startswith("KHR_animation_pointer")]
    if pointers:
        shown = ", ".join(pointers[:3]) + (", ..." if len(pointers) > 3 else "")
        return (f"animation {animation.name!r} uses KHR_animation_pointer in a way perftime does not read: its "
                f"{len(pointers)} channel(s) point at {shown} (pointers are read with FLOAT SCALAR/VEC2/VEC3/VEC4 "
                "outputs)")
    return (f"animation {animation.name!r} has {len(unread)} channel(s), none of them on a node's translation, "
            f"rotation, scale or weights (e.g. {unread[0][1]})")


def read_take(perf_path: Path, args: argparse.Namespace, scene, target):
    """The take in ``perf_path`` as the core takes it (:class:`retime.performance.Performance`).

    Its view and viewport: ``--view``/``--viewport``, else the recording's own
    (:class:`retime.performance.PerformedAgainst`), else the front view (the
    values view for a channel target) at 1280 x 720.  Prints what was cut off
    or left out; refuses a studio partial retake, which cannot time the whole
    animation by itself.
    """
    from capture.samples import performance_span
    from replay.load import load_performance
    from retime.camera import parse_viewport, view_spec_for
    from retime.performance import Performance, PerformedAgainst

    samples, meta = load_performance(perf_path)
    if meta.get("truncated"):
        print(f"warning: {perf_path} was cut off ({meta.get('problem') or 'no end record'}); "
              f"using the {len(samples)} samples before the cut", file=sys.stderr)
    if meta.get("dropped_invalid"):
        print(f"note: {meta['dropped_invalid']} sample(s) without a position (out of range) left out", file=sys.stderr)
    if meta.get("playback_speed", 1.0) != 1.0:
        print(f"note: performed at {meta['playback_speed']:g}x playback speed; times scaled back to full speed",
              file=sys.stderr)
    against = PerformedAgainst.from_header(meta.get("header"), str(perf_path))
    if against.partial:
        a, b = against.span
        raise UserError(
            f"{perf_path}: a partial retake made in the studio (keys {a:g}-{b:g} s only, on top of the timing the "
            "studio had then); it cannot time the whole animation by itself: open the scene in 'perftime studio', "
            "or use a take of the whole path"
        )
    view_spec = view_spec_for(target, args.view or against.view, scene)
    vp = args.viewport
    if vp is None and against.viewport is not None:
        vp = f"{against.viewport[0]}x{against.viewport[1]}"
    against = replace(against, view=view_spec, viewport=parse_viewport(vp or "1280x720"))
    return Performance.from_samples(performance_span(samples), against, name=str(perf_path))


def do_retime(args: argparse.Namespace, scene_path: Path, perf_path: Path, out: Path | None, force: bool = False):
    """Run the retiming described by ``args``; returns (scene file, result, written path)."""
    from retime.paths import motion_path
    from retime.performance import timing_path
    from retime.retime import RetimeOptions, check_moves, check_target, retime_animation
    from scenefiles import load_scene, save_scene

    check_retime_options(args)
    if out is not None and not force:
        for inp in (scene_path, perf_path):
            if out.resolve() == inp.resolve():
                raise UserError(f"-o {out}: that is an input file; refusing to overwrite it (pass --force to allow)")
    sf = load_scene(scene_path)
    scene = sf.scene
    if getattr(args, "shift_to_zero", False):
        shift_to_zero(scene)
    animation = scene.animation(args.animation)
    if not animation.channels:
        raise UserError(f"{scene_path}: {no_channels_message(scene, animation)}")
    from perftime.taps_ease import resolve_target  # --target, --with (a channel target's values are its path)

    target = resolve_target(scene, animation, args)
    performance = read_take(perf_path, args, scene, target)
    opts = RetimeOptions(
        method=args.method, start=args.start, fps=args.fps, snap=args.snap,
        feature_gap=args.feature_gap, take3d=getattr(args, "take3d", "auto"),
    )
    pins = _parse_pins(args.pin)
    _chans, _driving, tname = check_target(scene, animation, target)  # its message before the path's
    motion = motion_path(scene, animation, target, performance.view_factory(scene, animation), opts.samples)
    check_moves(motion, tname)
    take = timing_path(performance, motion, opts.take3d, opts.smoothing)  # 2-D or 3-D, decided here once
    from retime.jit import first_compile_note

    note = first_compile_note()
    if note:
        print(note, file=sys.stderr, flush=True)
    if take.three_d:
        print(f"note: 3-D take, used as take3d={take.mode}", file=sys.stderr)
        if pins:  # a 3-D take: the pins become anchors of the 3-D match (not routed through the 2-D editor)
            opts.pins = list(pins)
            pins = []
    # pins go through the editing API, so the rest of the match is recomputed around them
    corr = _pinned_correspondence(motion, performance, opts, pins) if pins else None
    result = retime_animation(scene, animation, target, performance, opts, correspondence=corr, motion=motion)
    if getattr(args, "ease", False):  # handle time offsets from the take's speed (perftime/taps_ease.py)
        from perftime.taps_ease import ease_result

        result = ease_result(result, target, getattr(args, "ease_window", None), getattr(args, "output", None))
    written = None
    if out is not None:
        written = save_scene(sf, result.scene, out, result.channels, force=force)
    return sf, result, written, target


def run(args: argparse.Namespace) -> int:
    if getattr(args, "taps", None):  # a file of taps, not a stroke (perftime/taps_ease.py)
        from perftime.taps_ease import run_taps

        return run_taps(args)
    from perftime.outputs import Outputs, scene_format
    from scenefiles import render_scene

    scene_path = Path(args.scene)
    perf_path = Path(args.performance)
    out = Path(args.output)
    fmt = scene_format("-o", out)  # the registry's format: an unknown suffix is refused before any work
    if args.start is not None and args.start < 0 and not fmt.negative_times:
        raise UserError(f"--start {args.start:g}: {fmt.noun} key times cannot be negative; give --start 0 or later")
    # every output is checked before any work, and all are written together at the end
    outputs = Outputs([scene_path, perf_path], force=args.force)
    outputs.claim_scene("-o", out)  # and the files its format writes beside it
    for opt, p in (("--report", args.report), ("--plot", args.plot)):
        if p is not None:
            outputs.claim(opt, p)
    t0 = time.perf_counter()
    sf, result, _, target = do_retime(args, scene_path, perf_path, None, force=args.force)
    outputs.add_inputs(sf.input_files())
    tname = target.label(sf.scene)
    from retime.retime import fit_warnings

    doubts = fit_warnings(result)
    for w in doubts:
        print(f"warning: {w}", file=sys.stderr)
    if doubts and not getattr(args, "accept_low_confidence", False):
        print("warning: nothing written; fix --view/--viewport/--target, or pass --accept-low-confidence to "
              "write it anyway", file=sys.stderr)
        return 3
    channels = list(result.channels)
    if args.shift_to_zero:  # every animation moved: write all their channels, not only the retimed ones
        ids = {id(c) for c in channels}
        channels += [c for a in result.scene.animations for c in a.channels if id(c) not in ids]
    files = [("-o", p, data) for p, data in render_scene(sf, result.scene, out, channels, force=args.force)]
    if args.report:
        text = report_text(result, {"scene": str(scene_path), "performance": str(perf_path),
                                    "output": str(out), "target": tname})
        files.append(("--report", Path(args.report), text.encode("utf-8")))
    if args.plot:
        from perftime.plot import render_plot

        files.append(("--plot", Path(args.plot), render_plot(result, title=f"{scene_path.name}: {tname}")))
    outputs.write_all(files)
    if not args.quiet:
        print_key_table(result)
    print_summary(result, tname)
    if args.report:
        print(f"report: {args.report}")
    if args.plot:
        print(f"picture: {args.plot}")
    print(f"wrote {out} in {time.perf_counter() - t0:.2f} s")
    return 0
