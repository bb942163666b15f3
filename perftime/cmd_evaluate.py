"""``perftime evaluate``: the paper's study, reproduced with simulated subjects.

Every study scene (``recordings/study/``) is performed once by each of N
simulated subjects (:func:`perftime.study.draw_subjects`) through a device
simulator, and every take is retimed with every correspondence method.  Each
result is scored with the paper's error (:func:`retime.study_metrics.paper_error`:
first keys aligned, mean absolute key error over keys 2..N, frames at 24 fps)
against the scene's desired timing, and methods are compared with the
Wilcoxon signed-rank test over subjects, per scene, against the default
method.  See docs/study.md.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np

from perftime.cli import UserError

if TYPE_CHECKING:
    from perftime.study import StudyScene, StudyTake, Subject

#: files written into the output folder
OUTPUTS = ("results.csv", "summary.csv", "study.png")
#: reference rows of the tables (not methods): the timing as keyed, and what the performer actually did
REFERENCES = ("initial", "performer")


def register(sub: argparse._SubParsersAction) -> None:
    from retime.correspondence import METHODS

    p = sub.add_parser(
        "evaluate",
        help="reproduce the paper's study: its four scenes, simulated subjects, its error and its statistics",
        description=(
            "Perform each study scene (recordings/study: bounce, osu, pencil, jingle) with N simulated subjects "
            "through a simulated device, retime every take with every method, and score each result as the paper "
            "does (first keys aligned, mean absolute key error over keys 2..N, frames at 24 fps) against the "
            "scene's desired timing. Prints the tables (error per scene and method, share of subjects more "
            "accurate with each method, Wilcoxon signed-rank test against the default method) and writes "
            "DIR/results.csv, DIR/summary.csv and DIR/study.png."
        ),
    )
    p.add_argument("--methods", nargs="+", metavar="METHOD", default=list(METHODS),
                   help=f"correspondence methods to compare, space or comma separated (default: all: {' '.join(METHODS)})")
    p.add_argument("--subjects", type=int, default=20, metavar="N", help="simulated subjects (default: 20)")
    p.add_argument("--seed", type=int, default=1, metavar="S", help="seed of the population and its takes (default: 1)")
    p.add_argument("--device", default="sim", choices=("sim", "mouse-sim", "hid-sim", "wand-sim"),
                   help="the device simulator the subjects perform through (default: sim; wand-sim renders camera "
                        "frames and takes about 3 s per take)")
    p.add_argument("--scenes", nargs="+", metavar="SCENE", default=None,
                   help="only these study scenes (default: bounce osu pencil jingle)")
    p.add_argument("--takes", action="store_true",
                   help="also write every take as DIR/takes/SCENE-SUBJECT.perf (a native recording whose header names "
                        "the scene, target, view and viewport, and keeps the subject's true and desired key times), "
                        "so 'perftime retime' or the studio can replay it")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for results.csv, summary.csv, study.png")
    p.add_argument("--force", action="store_true", help="replace those files if DIR already holds them")
    p.set_defaults(func=run)


# --------------------------------------------------------------------------- running
@dataclass
class Result:
    """One scene x subject x method: the paper's error and the method's own error.

    Attributes
    ----------
    error : float
        Paper's error against the desired timing, frames (NaN when the method failed).
    method_error : float
        The same measure against what the performer actually did (the truth), frames.
    trimmed_error : float
        The method's error against the truth on the take cut to where the pen moves (from the
        performer's true first key to its last), frames: a diagnostic that uses the truth, so it
        separates what the method does at the take's ends from its matching in between.
    failure : str
        Why the method failed ("" when it did not).
    """

    scene: str
    subject: str
    method: str
    error: float
    method_error: float
    trimmed_error: float = np.nan
    failure: str = ""


def _methods(values: list[str]) -> list[str]:
    from retime.correspondence import METHODS

    out: list[str] = []
    for v in values:
        for m in v.split(","):
            m = m.strip()
            if not m:
                continue
            if m not in METHODS:
                raise UserError(f"--methods: unknown method {m!r}; expected some of {', '.join(METHODS)}")
            if m not in out:
                out.append(m)
    if not out:
        raise UserError(f"--methods: expected at least one of {', '.join(METHODS)}")
    return out


def _check_outputs(out: Path, force: bool, takes: bool = False) -> None:
    if out.exists() and not out.is_dir():
        raise UserError(f"-o {out}: exists and is not a folder")
    there = [n for n in OUTPUTS if (out / n).exists()]
    if takes and (out / "takes").is_dir() and any((out / "takes").glob("*.perf")):
        there.append("takes/*.perf")
    if there and not force:
        raise UserError(f"-o {out}: already holds {', '.join(there)}; refusing to overwrite (choose another folder or pass --force)")
    parent = out if out.exists() else out.parent
    if not parent.exists():
        raise UserError(f"-o {out}: its parent folder {parent} does not exist")


class Progress:
    """A one-line progress bar on stderr (redrawn in place on a terminal, every 10 % otherwise)."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        self.total = max(total, 1)
        self.done = 0
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last_decile = -1

    def step(self, what: str) -> None:
        self.done += 1
        frac = self.done / self.total
        el = time.perf_counter() - self.t0
        bar = "#" * int(round(24 * frac))
        line = f"[{bar:<24}] {self.done}/{self.total} takes  {what}  {el:.0f} s"
        if self.tty:
            self.stream.write("\r" + line.ljust(78)[:120])
            if self.done == self.total:
                self.stream.write("\n")
        elif int(frac * 10) != self._last_decile or self.done == self.total:
            self._last_decile = int(frac * 10)
            self.stream.write(line + "\n")
        self.stream.flush()


def evaluate(methods: list[str], subjects: int, seed: int, device: str, scenes: list[str] | None,
             progress: Progress | None = None, takes_dir: Path | None = None) -> tuple[list[Result], dict]:
    """Run the study: every scene x subject x method.

    Returns
    -------
    results : list of Result
        Methods' results, and the :data:`REFERENCES` rows (``initial``: the
        scene as keyed; ``performer``: the subject's true timing, what a
        perfect retimer would give).
    info : dict
        ``scenes`` (StudyScene list), ``subjects`` (Subject list), ``seconds``.

    Parameters
    ----------
    takes_dir : Path, optional
        Write every take there as ``SCENE-SUBJECT.perf`` (:func:`write_take`).
    """
    from perftime.study import STUDY_SCENES, StudyError, draw_subjects, load_study_scenes, perform_scene, retime_take
    from retime.study_metrics import paper_error

    t0 = time.perf_counter()
    try:
        names = scenes or list(STUDY_SCENES)
        for n in names:
            if n not in STUDY_SCENES:
                raise StudyError(f"--scenes: unknown study scene {n!r}; expected some of {', '.join(STUDY_SCENES)}")
        scs = load_study_scenes(names)
        subs = draw_subjects(subjects, seed)
    except StudyError as exc:
        raise UserError(str(exc)) from None
    prog = progress or Progress(len(scs) * len(subs))
    out: list[Result] = []
    for sc in scs:
        for sub in subs:
            take = perform_scene(sub, sc, device)
            # one clock for everything: the device's, from its first sample
            t_rel = take.t - take.t[0]
            truth = take.truth - take.t[0]
            moving = (t_rel >= truth[0]) & (t_rel <= truth[-1])
            if takes_dir is not None:
                write_take(takes_dir / f"{sc.name}-{sub.name}.perf", sc, sub, take)
            out.append(Result(sc.name, sub.name, "initial", paper_error(sc.initial, sc.desired), np.nan))
            out.append(Result(sc.name, sub.name, "performer", paper_error(truth, sc.desired), 0.0, 0.0))
            for m in methods:
                try:
                    keys = retime_take(sc, t_rel, take.xy, m)
                except Exception as exc:  # a method that fails is counted, never fatal
                    out.append(Result(sc.name, sub.name, m, np.nan, np.nan, np.nan, f"{type(exc).__name__}: {exc}"))
                    continue
                try:
                    tm = t_rel[moving]
                    trimmed = paper_error(retime_take(sc, tm - tm[0], take.xy[moving], m), truth)
                except Exception:
                    trimmed = np.nan
                out.append(Result(sc.name, sub.name, m, paper_error(keys, sc.desired), paper_error(keys, truth), trimmed))
            prog.step(f"{sc.name} {sub.name}")
    return out, {"scenes": scs, "subjects": subs, "seconds": time.perf_counter() - t0}


def write_take(path: Path, sc: "StudyScene", sub: "Subject", take: "StudyTake") -> None:
    """Write a study take as a native recording (pixels of the scene's view), atomically.

    The header says what it was performed against (``scene``: the glTF's path, ``target``, ``view``,
    ``viewport``) and keeps, under ``extra.study``, the subject and the take's key times: ``truth``
    (when the performer passed each key, s on the recording's clock), ``desired`` and ``intended``.
    """
    from capture.samples import make_samples
    from replay.native import make_header, write_recording

    samples = make_samples(take.t, take.xy[:, 0], take.xy[:, 1])
    header = make_header(
        {"name": f"perftime evaluate ({take.device})", "scheme": take.device, "units": "pixels"},
        scene=str(sc.path), target=sc.target_spec, view=sc.view, viewport=list(sc.viewport),
        extra={"study": {"scene": sc.name, "subject": sub.name, "sloppiness": sub.sloppiness,
                         "tempo_scale": sub.tempo_scale, "device": take.device,
                         "truth": [float(v) for v in take.truth],
                         "desired": [float(v) for v in sc.desired], "intended": [float(v) for v in take.intended]}},
    )
    write_recording(path, samples, header, overwrite=True, end={"reason": "simulated study take"})


# --------------------------------------------------------------------------- tables
def _errors(results: list[Result], scene: str, method: str, attr: str = "error") -> np.ndarray:
    return np.array([getattr(r, attr) for r in results if r.scene == scene and r.method == method], dtype=float)


def summarise(results: list[Result], methods: list[str], default: str) -> list[dict]:
    """One row per scene x method (and reference): n, failures, mean/sd/median/p90 of the error, the test."""
    from retime.study_metrics import compare

    rows = []
    scenes = list(dict.fromkeys(r.scene for r in results))
    for sc in scenes:
        base = _errors(results, sc, default)
        for m in list(REFERENCES) + methods:
            e = _errors(results, sc, m)
            me = _errors(results, sc, m, "method_error")
            te = _errors(results, sc, m, "trimmed_error")
            ok = np.isfinite(e)
            row = {"scene": sc, "method": m, "n": int(e.size), "failed": int((~ok).sum()),
                   "mean_frames": float(np.mean(e[ok])) if ok.any() else np.nan,
                   "sd_frames": float(np.std(e[ok], ddof=1)) if ok.sum() > 1 else np.nan,
                   "median_frames": float(np.median(e[ok])) if ok.any() else np.nan,
                   "p90_frames": float(np.percentile(e[ok], 90)) if ok.any() else np.nan,
                   "method_error_mean_frames": float(np.nanmean(me)) if np.isfinite(me).any() else np.nan,
                   "trimmed_error_median_frames": float(np.nanmedian(te)) if np.isfinite(te).any() else np.nan}
            if m != default and m in methods or m == "performer":
                both = ok & np.isfinite(base)
                c = compare(e[both], base[both]) if both.sum() >= 1 else None
                row.update({"vs": default, "pairs": int(both.sum()),
                            "better_share": c.a_better if c else np.nan, "default_better_share": c.b_better if c else np.nan,
                            "wilcoxon_n": c.n if c else 0, "W": c.w if c else np.nan, "z": c.z if c else np.nan,
                            "p": c.p if c else np.nan, "p_exact": c.p_exact if c else np.nan})
            rows.append(row)
    return rows


def _f(v: float, nd: int = 2) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.{nd}f}"


def _p(v: float) -> str:
    if v is None or not np.isfinite(v):
        return "-"
    return f"{v:.4f}" if v >= 1e-4 else f"{v:.1e}"


def tables(rows: list[dict], methods: list[str], default: str, info: dict) -> str:
    """The paper-style tables as text."""
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    by = {(r["scene"], r["method"]): r for r in rows}
    w = 13
    lines = []
    subs = info["subjects"]
    lines.append(f"{len(subs)} simulated subjects (sloppiness {min(s.sloppiness for s in subs):.2f}..{max(s.sloppiness for s in subs):.2f}), "
                 f"device {info['device']}, seed {info['seed']}; error: first keys aligned, mean |key error| over keys 2..N, frames @24 fps")
    lines.append("")
    lines.append("Table 2 (paper style): error per scene, frames: mean (sd) median")
    lines.append("  " + "method".ljust(w) + "".join(s.ljust(22) for s in scenes))
    for m in list(REFERENCES) + methods:
        label = {"initial": "(as keyed)", "performer": "(performer)"}.get(m, m + (" *" if m == default else ""))
        cells = []
        for s in scenes:
            r = by[(s, m)]
            c = f"{_f(r['mean_frames'])} ({_f(r['sd_frames'])}) {_f(r['median_frames'])}"
            if r["failed"]:
                c += f" F{r['failed']}"
            cells.append(c.ljust(22))
        lines.append("  " + label.ljust(w) + "".join(cells))
    lines.append("  (as keyed): the scene's arbitrary timing left alone; (performer): the subject's true timing, "
                 "what a perfect retimer would give; * default; Fn: n failures")
    lines.append("")
    lines.append("Method's own error, frames, against what the performer did (not the desired timing): "
                 "mean | median on the take cut to where the pen moves")
    lines.append("  " + "method".ljust(w) + "".join(s.ljust(16) for s in scenes))
    for m in methods:
        lines.append("  " + m.ljust(w) + "".join(
            f"{_f(by[(s, m)]['method_error_mean_frames'])} | {_f(by[(s, m)]['trimmed_error_median_frames'])}".ljust(16)
            for s in scenes))
    lines.append("  (the cut uses the performer's truth: a diagnostic of where a method loses time -- at the take's "
                 "ends, or in the matching between them)")
    others = [m for m in methods if m != default]
    if others:
        lines.append("")
        lines.append(f"Share of subjects more accurate with each method than with {default} (method / {default})")
        lines.append("  " + "method".ljust(w) + "".join(s.ljust(14) for s in scenes))
        for m in others:
            lines.append("  " + m.ljust(w) + "".join(
                f"{100 * by[(s, m)]['better_share']:.0f}% / {100 * by[(s, m)]['default_better_share']:.0f}%".ljust(14)
                for s in scenes))
        lines.append("")
        lines.append(f"Table 3 (paper style): Wilcoxon signed-rank test, each method against {default}, per scene")
        lines.append(f"  W = sum of signed ranks of (method - {default}) (positive: {default} more accurate), "
                     "z its normal approximation, p two-tailed (normal / exact)")
        lines.append("  " + "scene".ljust(9) + "method".ljust(w) + "n".rjust(4) + "W".rjust(8) + "z".rjust(8)
                     + "p".rjust(10) + "p exact".rjust(10))
        for s in scenes:
            for m in others:
                r = by[(s, m)]
                lines.append("  " + s.ljust(9) + m.ljust(w) + str(r["wilcoxon_n"]).rjust(4) + _f(r["W"], 0).rjust(8)
                             + _f(r["z"]).rjust(8) + _p(r["p"]).rjust(10) + _p(r["p_exact"]).rjust(10))
        paper = [m for m in others if m in ("minmax", "curvature", "contour", "hybrid")]
        if default in methods and paper:
            wins = [s for s in scenes
                    if all(by[(s, default)]["median_frames"] <= by[(s, m)]["median_frames"] + 1e-12 for m in paper)]
            lines.append("")
            lines.append(f"{default}'s median error no worse than every paper method's ({', '.join(paper)}) on "
                         f"{len(wins)} of {len(scenes)} scenes" + (f": {', '.join(wins)}" if wins else ""))
    return "\n".join(lines)


# --------------------------------------------------------------------------- files
def results_csv(results: list[Result], methods: list[str]) -> str:
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(["scene", "subject", "method", "error_frames"])
    for r in results:
        if r.method in methods:
            wr.writerow([r.scene, r.subject, r.method, "" if not np.isfinite(r.error) else f"{r.error:.6f}"])
    return buf.getvalue()


SUMMARY_COLUMNS = ("scene", "method", "n", "failed", "mean_frames", "sd_frames", "median_frames", "p90_frames",
                   "method_error_mean_frames", "trimmed_error_median_frames", "vs", "pairs", "better_share", "default_better_share", "wilcoxon_n",
                   "W", "z", "p", "p_exact")


def summary_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    wr = csv.writer(buf, lineterminator="\n")
    wr.writerow(SUMMARY_COLUMNS)
    for r in rows:
        vals = []
        for c in SUMMARY_COLUMNS:
            v = r.get(c, "")
            if isinstance(v, float):
                v = "" if not np.isfinite(v) else f"{v:.6g}"
            vals.append(v)
        wr.writerow(vals)
    return buf.getvalue()


def chart_png(results: list[Result], methods: list[str], default: str, title: str) -> bytes:
    """Box plots of the error per scene and method (references in grey), PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    scenes = list(dict.fromkeys(r.scene for r in results))
    cols = list(REFERENCES) + methods
    fig = Figure(figsize=(12, 6.5), dpi=100)
    axes = fig.subplots(1, len(scenes), sharey=True, squeeze=False)[0]
    palette = ["#bbbbbb", "#888888", "#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#d62728", "#8c564b"]
    for ax, s in zip(axes, scenes):
        data = [_errors(results, s, m) for m in cols]
        data = [d[np.isfinite(d)] for d in data]
        bp = ax.boxplot([d if d.size else np.array([np.nan]) for d in data], patch_artist=True, widths=0.6,
                        showfliers=True, flierprops={"markersize": 3})
        for i, patch in enumerate(bp["boxes"]):
            patch.set_facecolor(palette[i % len(palette)])
            if cols[i] == default:
                patch.set_edgecolor("black")
                patch.set_linewidth(2)
        ax.set_xticks(range(1, len(cols) + 1))
        ax.set_xticklabels(["as keyed" if c == "initial" else c for c in cols], rotation=45, ha="right", fontsize=9)
        ax.set_title(s)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("error, frames @24 fps (first keys aligned, keys 2..N)")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    from atomicio import write_atomic_all
    from retime.retime import RetimeOptions

    methods = _methods(args.methods)
    if args.subjects < 1:
        raise UserError(f"--subjects {args.subjects}: expected at least 1 subject")
    if args.seed < 0:
        raise UserError(f"--seed {args.seed}: expected a number >= 0")
    out = Path(args.output)
    _check_outputs(out, args.force, args.takes)
    default = RetimeOptions().method
    if default not in methods:
        default = methods[0]
    takes_dir = out / "takes" if args.takes else None
    if takes_dir is not None:
        takes_dir.mkdir(parents=True, exist_ok=True)
    results, info = evaluate(methods, args.subjects, args.seed, args.device, args.scenes, takes_dir=takes_dir)
    info.update(device=args.device, seed=args.seed)
    rows = summarise(results, methods, default)
    text = tables(rows, methods, default, info)
    fails = [r for r in results if r.failure]
    if fails:
        text += f"\n\n{len(fails)} retimings failed; first: {fails[0].scene} {fails[0].subject} {fails[0].method}: {fails[0].failure}"
    title = (f"perftime evaluate: {len(info['subjects'])} simulated subjects, device {args.device}, seed {args.seed}")
    png = chart_png(results, methods, default, title)
    out.mkdir(exist_ok=True)
    write_atomic_all([(out / "results.csv", results_csv(results, methods).encode("utf-8")),
                      (out / "summary.csv", summary_csv(rows).encode("utf-8")), (out / "study.png", png)])
    print(text)
    print(f"\n{len(results)} rows in {info['seconds']:.1f} s; wrote {out / 'results.csv'}, {out / 'summary.csv'}, "
          f"{out / 'study.png'}")
    return 0
