"""``perftime studio``: one window to perform, see the match, fix it, preview and save."""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
from pathlib import Path

from perftime.cli import UserError
from scenefiles.registry import find_format, suffix_list


def register(sub: argparse._SubParsersAction) -> None:
    from retime.correspondence import DEFAULT_METHOD, METHODS

    p = sub.add_parser(
        "studio",
        help="interactive window: perform over the path, see and fix the match, preview, save",
        description=textwrap.fill(
            "Open SCENE in a window showing the target's motion path with numbered keys. Press P and "
            "perform: trace the path at the speed you imagine (mouse by default, or --device). The match "
            "between your stroke and the path is drawn numbered and coloured by confidence; fix it with E, "
            "retake a span of keys with K, preview with Space, save with Ctrl+S (as SCENE-retimed.EXT beside "
            "the input, never over it). Every take is recorded in SCENE.takes/. Press H in the window for "
            "every key and mouse action.", 78),
        epilog=(
            "examples:\n"
            "  perftime studio ball.gltf\n"
            "  perftime studio ball.gltf --device hid://056a:0357 --view fit\n"
            "  perftime studio ball.gltf --device 'wand://0?marker=aruco&id=7&mode=3d'\n"
            "  perftime studio ball.gltf --screenshot shots/   (scripted session, no display needed)"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scene", metavar="SCENE", nargs="?", default=None,
                   help=f"the scene ({suffix_list()}; with --screenshot: copied into DIR/scene first; "
                        "default there: the bundled bouncing ball)")
    p.add_argument("--target", metavar="NODE[@x,y,z]", default=None,
                   help="node to perform (default: the one that moves most), or a channel whose values are performed: "
                        "NODE:weights or a KHR_animation_pointer (default for an animation that moves no node: its "
                        "first channel)")
    p.add_argument("--animation", metavar="NAME", default=None, help="which animation (default: the first)")
    p.add_argument("--device", metavar="URL", default=None,
                   help="input for takes: mouse: (default), hid://VID:PID, serial:///dev/ttyUSB0?protocol=isdv4, "
                        "wand://0?marker=aruco&id=7, replay://take.perf, sim:path?period=3 (a simulated pen "
                        "tracing the path); 'perftime devices' lists what is attached")
    p.add_argument("--view", metavar="SPEC", default=None,
                   help="front, side, top, fit (the plane that fits the path best), orbit:AZ,EL (degrees) or a "
                        "scene camera's name (default: front; values, each axis filling the viewport, for a channel's values)")
    p.add_argument("--viewport", metavar="WxH", default="1280x720",
                   help="logical viewport the path is projected into and takes are stored in (default: 1280x720)")
    p.add_argument("--size", metavar="WxH", default="1400x880", help="initial window size (resizable; default 1400x880)")
    p.add_argument("--method", choices=list(METHODS), default=DEFAULT_METHOD,
                   help=f"matching method after each take (default: {DEFAULT_METHOD}); M cycles in the window")
    p.add_argument("-o", "--output", metavar="OUT", default=None,
                   help=f"where Ctrl+S saves the retimed scene ({suffix_list()}; default: SCENE-retimed.EXT beside "
                        "the scene); never the input unless --force")
    p.add_argument("--force", action="store_true", help="allow --output to be the input scene")
    p.add_argument("--takes", metavar="DIR", default=None, help="where takes are recorded (default: SCENE.takes/ beside the scene)")
    p.add_argument("--no-record", action="store_true", help="do not record takes")
    p.add_argument("--screenshot", metavar="DIR", default=None,
                   help="run a scripted session headless (open, perform with a simulated pen, fix the match, "
                        "retake a span, preview, save) and write a PNG of each state into DIR, then exit")
    p.set_defaults(func=run)


def _size(text: str, opt: str) -> tuple[int, int]:
    from retime.camera import parse_viewport

    try:
        return parse_viewport(text)
    except Exception as exc:
        msg = str(exc)
        raise UserError(msg.replace("--viewport", opt) if text in msg else f"{opt} {text!r}: {msg}") from None


def run(args: argparse.Namespace) -> int:
    from perftime.studio.session import Session, StudioError

    viewport = _size(args.viewport, "--viewport")
    size = _size(args.size, "--size")
    if args.screenshot is not None:
        from perftime.studio.tour import run_tour
        from retime.correspondence import DEFAULT_METHOD
        from retime.errors import RetimeError

        # the scripted session performs with its own simulated pen in the front view: say what it ignores
        ignored = [opt for opt, given in (("--device", args.device), ("--view", args.view), ("--target", args.target),
                                          ("--animation", args.animation), ("-o/--output", args.output),
                                          ("--takes", args.takes), ("--no-record", args.no_record),
                                          ("--force", args.force), ("--method", args.method != DEFAULT_METHOD))
                   if given]
        for opt in ignored:
            print(f"warning: {opt} has no effect with --screenshot (the scripted session uses its own simulated pen, "
                  "the front view and the scene's first animation)", file=sys.stderr)
        out = Path(args.screenshot)
        try:
            files, summary = run_tour(out, scene=Path(args.scene) if args.scene else None, size=size,
                                      viewport=viewport, progress=lambda m: print(m, flush=True))
        except (RetimeError, StudioError) as exc:
            msg = str(exc)
            raise UserError(msg if (args.scene is None or str(args.scene) in msg) else f"{args.scene}: {msg}") from None
        for f in files:
            print(f"screenshot: {f}")
        print(f"saved: {summary['saved']}")
        return 0
    if args.scene is None:
        raise UserError("SCENE is required (or --screenshot DIR for the scripted session)")
    scene = Path(args.scene)
    if not scene.exists():
        raise UserError(f"{scene}: no such scene file")
    out = Path(args.output) if args.output else None
    if out is not None:
        if find_format(out) is None:
            raise UserError(f"--output {out}: expected a {suffix_list()} file name")
        if out.resolve() == scene.resolve() and not args.force:
            raise UserError(f"--output {out}: that is the input scene; refusing to overwrite it (pass --force to allow)")
    if args.takes is not None and Path(args.takes).exists() and not Path(args.takes).is_dir():
        raise UserError(f"--takes {args.takes}: not a folder")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or os.environ.get("SDL_VIDEODRIVER")
            or sys.platform in ("win32", "darwin")):
        raise UserError("no display: the studio needs a window (set DISPLAY, or try "
                        "'perftime studio --screenshot DIR' for a headless scripted session)")
    try:
        session = Session(scene, target=args.target, animation=args.animation, view=args.view,
                          viewport=viewport, method=args.method)
    except StudioError as exc:
        raise UserError(str(exc)) from None
    from perftime.studio.app import Studio

    try:
        studio = Studio(session, device=args.device, size=size, record=not args.no_record,
                        takes_dir=Path(args.takes) if args.takes else None, output=out, force=args.force)
    except Exception as exc:
        from capture.errors import CaptureError

        if isinstance(exc, CaptureError):
            raise
        raise UserError(f"cannot open the studio window: {exc}") from None
    print(f"studio: {scene} (target {session.target_name}, view {session.view_spec}); H in the window for help")
    from retime.jit import first_compile_note

    note = first_compile_note(", at the first match; the window waits meanwhile")
    if note:
        print(note, flush=True)
    code = studio.run()
    if session.last_saved:
        print(f"saved: {session.last_saved}")
    elif session.result is not None:
        print("note: the retiming was not saved")
    return code
