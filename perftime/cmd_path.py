"""``perftime path``: the target's motion path, as a view shows it, written as a take.

The file is a performance CSV (``t,x,y``; with ``--3d`` also ``z``) whose
samples are the animation itself, sampled at ``--rate`` over its own key
range: retiming the scene with it changes no key.  It is useful to plot a
path, to compare two timings of it, and to make test takes of any scene.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from perftime.cli import UserError

if TYPE_CHECKING:
    from retime.scene import Animation, Scene, Target

#: most samples one path file may hold (a typo in --rate should not fill the disk)
MAX_SAMPLES = 2_000_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "path",
        help="write the target's motion path, as a view shows it, as a take (CSV)",
        description=(
            "Sample the target's motion path over the animation's own time and write it as a performance CSV "
            "(t in seconds of animation time, x, y in viewport pixels, origin top-left, y down: the convention "
            "of a take drawn in that view). 'perftime retime SCENE PATH.csv' with the same target gives back the "
            "keys as they are; a copy of the file with other times is a test take of the scene."
        ),
    )
    from scenefiles.registry import suffix_list

    p.add_argument("scene", metavar="SCENE", help=f"the animated scene ({suffix_list()})")
    p.add_argument("--target", metavar="TARGET", default=None,
                   help="whose path to write: NODE, NODE@x,y,z (a point in its frame), NODE:weights (morph target "
                        "weights) or a KHR_animation_pointer such as /materials/0/pbrMetallicRoughness/"
                        "baseColorFactor, a channel optionally with [i,j,k] (up to three components; default the "
                        "first three that change) (default: the node that moves the most)")
    p.add_argument("--animation", metavar="NAME", default=None, help="which animation (default: the first)")
    p.add_argument("--view", metavar="SPEC", default=None,
                   help="the view: a scene camera's name, front, side, top, fit, orbit:AZ,EL or values (a channel's "
                        "values filling the viewport), framed as 'perftime retime' frames it (default: front, or "
                        "values for a channel target)")
    p.add_argument("--viewport", metavar="WxH", default="1280x720", help="viewport size in pixels (default: 1280x720)")
    p.add_argument("--rate", type=float, metavar="HZ", default=500.0,
                   help="samples per second of animation time (default: 500, so a feature is found within 2 ms); the last key's time is always a sample")
    p.add_argument("--3d", dest="three_d", action="store_true",
                   help="write x, y, z as a 3-D take carries them: the camera's frame in the OpenCV convention "
                        "(x right, y down, z forward, away from the camera), scene units, instead of pixels")
    p.add_argument("-o", "--output", required=True, metavar="PATH.csv", help="the CSV to write (atomically)")
    p.add_argument("--force", action="store_true", help="replace OUT if it exists")
    p.set_defaults(func=run)


def path_times(t0: float, t1: float, rate: float) -> np.ndarray:
    """Sample times from ``t0`` to ``t1`` at ``rate`` Hz, both ends included.

    Parameters
    ----------
    t0, t1 : float
        First and last key time, seconds, ``t1 > t0``.
    rate : float
        Samples per second.

    Returns
    -------
    ndarray, shape (m,)
        Seconds, strictly increasing; ``t0 + k / rate`` and then ``t1``
        (the last uniform sample is dropped when it would lie within a
        hundredth of a period of ``t1``).
    """
    n = int(np.floor((t1 - t0) * rate + 1e-9))
    t = t0 + np.arange(n + 1) / rate
    t = t[t < t1 - 0.01 / rate]
    return np.concatenate([t, [t1]])


def sample_path(scene: "Scene", animation: "Animation", target: "Target", view_spec: str, width: int, height: int,
                rate: float, three_d: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
    """The target's path over its key range, projected as ``perftime retime`` would show it.

    Parameters
    ----------
    scene, animation, target
        What to sample (:mod:`retime.scene`).
    view_spec : str
        A :func:`retime.camera.make_view` spec.
    width, height : int
        Viewport, pixels.
    rate : float
        Samples per second of animation time.
    three_d : bool
        Positions in the camera's frame (OpenCV convention, scene units)
        instead of pixels.

    Returns
    -------
    t : ndarray, shape (m,)
        Animation time, seconds: every ``1 / rate`` from the first key, the
        last key, and every key time in between.
    pos : ndarray, shape (m, 2) or (m, 3)
        Pixels (origin top-left, y down), or camera-frame x, y, z.
    view : dict
        :meth:`retime.camera.View.describe` of the view used.
    """
    from retime.camera import make_view
    from retime.paths import motion_path
    from retime.retime import RetimeOptions

    def view_factory(world: np.ndarray):
        return make_view(scene, view_spec, world, width, height, animation)

    # frame the view exactly as retiming frames it: on the same dense sampling of the path
    motion = motion_path(scene, animation, target, view_factory, RetimeOptions().samples)
    t0, t1 = float(motion.t[0]), float(motion.t[-1])
    n = (t1 - t0) * rate
    if n > MAX_SAMPLES:
        raise UserError(f"--rate {rate:g}: {n:.3g} samples over {t1 - t0:g} s; at most {MAX_SAMPLES} (lower the rate)")
    # every key time is a sample too, so a feature at a key is at a sample of the file as on the path
    keys = motion.t[np.isin(motion.t, _key_times(scene, animation, target))]
    t = np.unique(np.concatenate([path_times(t0, t1, rate), keys]))
    world = scene.world_points(target, t, animation)
    if three_d:
        c = motion.view.camera_points(world)
        pos = np.column_stack([c[:, 0], -c[:, 1], -c[:, 2]])
    else:
        pos = motion.view.project(world)
    return t, pos, motion.view.describe()


def _key_times(scene: "Scene", animation: "Animation", target: "Target") -> np.ndarray:
    """Every key time of the channels that drive ``target``, seconds, sorted, unique."""
    from retime.retime import warp_knots

    return warp_knots(scene, animation, target)[0]


def run(args: argparse.Namespace) -> int:
    from capture.samples import make_samples
    from replay.csvfile import write_performance_csv
    from replay.native import make_header
    from retime.camera import parse_viewport
    from scenefiles import load_scene
    from retime.camera import view_spec_for
    from perftime.taps_ease import resolve_target

    scene_path = Path(args.scene)
    out = Path(args.output)
    if not (np.isfinite(args.rate) and args.rate > 0):
        raise UserError(f"--rate {args.rate:g}: expected a positive number of samples per second")
    if out.exists() and out.resolve() == scene_path.resolve():
        raise UserError(f"-o {out}: that is the scene; refusing to overwrite it")
    if out.exists() and not args.force:
        raise UserError(f"-o {out}: exists; refusing to overwrite it (choose another name or pass --force)")
    if out.suffix.lower() != ".csv":
        raise UserError(f"-o {out}: expected a .csv file name (the path is written as a performance CSV)")
    width, height = parse_viewport(args.viewport)
    sf = load_scene(scene_path)
    scene = sf.scene
    animation = scene.animation(args.animation)
    if not animation.channels:
        raise UserError(f"{scene_path}: animation {animation.name!r} has no channels")
    target = resolve_target(scene, animation, args)
    tname = target.label(scene)
    view_spec = view_spec_for(target, args.view, scene)
    if args.three_d and not target.spatial:
        raise UserError(f"--3d: {tname} is a channel's values, not a point in space; leave out --3d")
    t, pos, view = sample_path(scene, animation, target, view_spec, width, height, args.rate, args.three_d)
    samples = make_samples(t, pos[:, 0], pos[:, 1], z=pos[:, 2] if args.three_d else None)
    header = make_header(
        {"name": "perftime path", "scheme": "path", "units": "camera frame, scene units" if args.three_d else "pixels"},
        scene=str(scene_path), target=args.target or target.spec(scene),
        # a 3-D file's x, y are not pixels of the view: a retime of it must not take the view from here
        view=None if args.three_d else view_spec, viewport=None if args.three_d else [width, height],
        extra={"path": {"rate": float(args.rate), "animation": animation.name, "view": view,
                        "frame": "opencv-camera" if args.three_d else "viewport-pixels"}},
    )
    write_performance_csv(out, samples, overwrite=args.force, header=header)
    print(f"target {tname}: {t.shape[0]} samples, {t[0]:g} s to {t[-1]:g} s at {args.rate:g} Hz, "
          f"view {view_spec} {width}x{height}{' (3-D, camera frame)' if args.three_d else ''}")
    print(f"wrote {out}")
    return 0
