"""``perftime demo``: retime the bundled bouncing ball with its bundled performance."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from perftime.cli import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="retime the bundled bouncing-ball scene with a bundled performance (no hardware needed)",
        description=(
            "Retime a bundled glTF scene (a ball bouncing five times, keyed every half second) to a bundled "
            "performance of it, then write the retimed glTF, a JSON report and a PNG showing both paths with "
            "numbered correspondences and the old against the new key times."
        ),
    )
    p.add_argument("-o", "--output-dir", default="perftime-demo", metavar="DIR",
                   help="folder for the results, created if missing (default: ./perftime-demo)")
    p.add_argument("-q", "--quiet", action="store_true", help="print no key table")
    p.set_defaults(func=run)


def _copy_for_studio(scene: Path, out_dir: Path) -> Path | None:
    """A copy of the bundled scene to open in the studio (its takes then land beside it, not in the package)."""
    from perftime.studio.tour import scene_copy

    try:
        return scene_copy(scene, out_dir / "studio", overwrite=False)
    except OSError:
        return None


def run(args: argparse.Namespace) -> int:
    import recordings
    from perftime.cmd_retime import do_retime, print_key_table, print_summary, write_report
    from perftime.plot import plot_result
    from retime.correspondence import DEFAULT_METHOD

    scene = recordings.path("bounce", "bounce.gltf")
    perf = recordings.path("bounce", "bounce-performance.csv")
    if not scene.exists() or not perf.exists():
        raise UserError(f"the bundled demo data is missing from {scene.parent}; reinstall perftime")
    out_dir = Path(args.output_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--output-dir {out_dir}: cannot create it ({exc.strerror})") from None
    ns = argparse.Namespace(
        target="Ball", animation=None, view="front", viewport="1280x720", method=DEFAULT_METHOD,
        feature_gap=None, start=None, fps=None, snap=False, pin=[],
    )
    t0 = time.perf_counter()
    print(f"scene:       {scene}")
    print(f"performance: {perf}")
    sf, result, written, target = do_retime(ns, scene, perf, out_dir / "bounce-retimed.gltf")
    if not args.quiet:
        print_key_table(result)
    print_summary(result, "Ball")
    report = out_dir / "bounce-report.json"
    write_report(report, result, {"scene": str(scene), "performance": str(perf), "output": str(written),
                                  "target": "Ball"})
    picture = plot_result(result, out_dir / "bounce-retimed.png", title="bundled demo: bouncing ball")
    print(f"retimed scene: {written}")
    print(f"report:        {report}")
    print(f"picture:       {picture}")
    studio_scene = _copy_for_studio(scene, out_dir)
    print(f"done in {time.perf_counter() - t0:.2f} s")
    if studio_scene is not None:
        print(f"perform it yourself: perftime studio {studio_scene}")
    return 0
