"""Real hand-drawn strokes as fidelity cases for ``bench_real_strokes.py`` (importable from tests).

Unlike :mod:`benchmarks.fidelity_scenes`, whose takes come from a simulated
performer, these takes are strokes people drew:

``omniglot-mouse``  about 200 single strokes of Omniglot characters drawn in a web browser by
                    Mechanical Turk workers (Lake et al. 2015, MIT licence), a seeded sample kept in
                    ``tests/fixtures/strokes/omniglot-strokes.json`` (see PROVENANCE.txt there):
                    raw browser mouse events, ``x, y`` in the 105-unit canvas of the character
                    images (Omniglot's "motor space", y already up), ``t`` in ms.  A mouse reports
                    only when it moves, at uneven intervals, some events share a millisecond.
``penpartner-pen``  the two hover strokes of the real Wacom PenPartner hid-recorder capture
                    (``tests/fixtures/tablets/captures``), decoded as ``tests/test_hid_pen.py``
                    does: in-range samples with finite x, y (mm, flipped so y is up), split at
                    gaps over 0.1 s; a tablet streaming continuously at ~125 Hz.

The key times of such a stroke are not known exactly: the truth below is
read off the events, so it is good to about one sample interval.

How a stroke (samples ``x, y, t``, t in seconds) becomes a case
----------------------------------------------------------------

1. **Clean.**  Of samples sharing a timestamp only the last is kept (as
   :meth:`retime.paths.TimingPath.from_arrays` does).  Leading samples are
   dropped while the step from the first to the next is more than
   :data:`STALE_STEP` (5) times the stroke's median non-zero step (a stale
   mousedown position; Omniglot has some).  The stroke qualifies if it then
   has >= :data:`MIN_SAMPLES` (30) samples, >= :data:`MIN_DISTINCT` (25)
   distinct positions, lasts >= :data:`MIN_SECONDS` (0.5 s) and its arc is
   >= :data:`MIN_ARC` (60) canvas units -- 60 of Omniglot's 105, and for
   the tablet the same fraction of its 65 mm wide active area (37.1 mm),
   as a 60 mm arc would be most of that small tablet.  A stroke whose time
   goes backwards (16 Omniglot strokes) does not qualify either: no
   performance can have that.
2. **Points.**  Consecutive equal positions merge into points ``P_j``
   (``j = 0..m-1``) with ``tf_j`` (the first time reported there) and
   ``tl_j`` (the last).
3. **Leaving.**  ``delta`` is the median positive interval between the
   stroke's samples; ``leave_j = max(tl_j, tf_{j+1} - delta)`` for
   ``j < m - 1`` and ``leave_{m-1} = tl_{m-1}``: a mouse reports only when it
   moves, so after its last report at ``P_j`` it stood there until about one
   interval before the next report.  For a continuously streaming tablet this
   is just ``tl_j``.
4. **Keys.**  The points nearest every 1/8 of the stroke's arc (the ends
   excluded), plus corners (points where the direction from ``P_{j-3}`` to
   ``P_j`` and the one from ``P_j`` to ``P_{j+3}`` differ by more than 60
   degrees, one per run of such points: the sharpest), plus both ends; a key
   fewer than 2 points after the previous one is dropped (never the last:
   then the one before it goes).
5. **Truth** (seconds from the take's first sample), from the pen's *visit*
   to the key's point: the run of samples around the key's first report
   that stay within ``r`` of the point, ``r`` the device's quantum (the
   stroke's least non-zero step, times 1.01), so a pen that runs one pixel
   past a turn, pauses and comes back is one visit; any key but the ends at
   the middle of the visit's first sample and its leaving (its last sample's
   ``max(t_i, t_{i+1} - delta)``): the pen passed there, or the middle of its
   dwell there.  The first key at ``leave_0`` (when the pen leaves its very
   first position), the last at ``tf_{m-1}`` (when it first reports the
   last one).  A key whose
   point the pen visits again after going more than ``3 r`` away is
   *revisited*: its truth is ambiguous (which visit did the performer
   mean?), and the benchmark reports such keys apart.
6. **Scene.**  One node whose translation is
   ``Curve.from_keys(old, (P[keys], 0), Interp.BEZIER)`` with old key times
   0.3 s apart (a novice's arbitrary timing), seen by
   ``make_view(scene, "front", world, W, H, anim)`` as
   :class:`benchmarks.fidelity_scenes.FidelityScene` does.  The take is every
   cleaned sample (repeated positions included, as the device delivered
   them) projected by the motion path's view, with its times as given.

Key kinds (:attr:`RealCase.kinds`): ``start``, ``end``, ``corner``, ``pass``.

Rebuild the Omniglot fixture (it is committed; this only documents and
repeats how it was made)::

    python benchmarks/real_strokes.py --rebuild /work/.mirror/brendenlake+omniglot/repo
"""

from __future__ import annotations

import io
import json
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # runnable from anywhere in the checkout
    sys.path.insert(0, str(ROOT))

from benchmarks.fidelity_scenes import H, W, _one_node, _xyz, retimed_knots  # noqa: E402
from retime.camera import View, make_view  # noqa: E402
from retime.curves import Curve, Interp  # noqa: E402
from retime.paths import MotionPath, motion_path  # noqa: E402
from retime.retime import warp_knots  # noqa: E402
from retime.scene import Animation, Scene, Target  # noqa: E402

FIXTURES = ROOT / "tests" / "fixtures" / "strokes"
OMNIGLOT_FILE = FIXTURES / "omniglot-strokes.json"
PENPARTNER_FILE = ROOT / "tests" / "fixtures" / "tablets" / "captures" / "wacom-penpartner.hidrecord.txt"
SETS = ("omniglot-mouse", "penpartner-pen")
KINDS = ("start", "pass", "corner", "end")

STALE_STEP = 5.0  #: a leading step this many median steps long is a stale mousedown position
MIN_SAMPLES = 30
MIN_DISTINCT = 25
MIN_SECONDS = 0.5
MIN_ARC = 60.0  #: canvas units, on a canvas OMNIGLOT_CANVAS wide
OMNIGLOT_CANVAS = 105.0  #: Omniglot's canvas (its images are 105 x 105; motor space is image space, y negated)
PENPARTNER_CANVAS = 65.0  #: the PenPartner's active area is 65 x 46.4 mm
PEN_GAP = 0.1  #: s; the tablet capture is split into strokes at longer gaps
ARC_EIGHTHS = 8
CORNER_SPAN = 3  #: points either side for the corner's two directions
CORNER_DEG = 60.0
MIN_KEY_GAP = 2  #: points between consecutive keys
OLD_SPACING = 0.3  #: s between the scene's old key times
MOTION_SAMPLES = 4000

#: the fixture's sample: this many qualifying strokes from each zip, with this seed
SAMPLE_PER_ZIP = 100
SAMPLE_SEED = 2015
OMNIGLOT_ZIPS = ("python/strokes_background_small1.zip", "python/strokes_background_small2.zip")


# --------------------------------------------------------------------------- strokes
@dataclass(frozen=True)
class Stroke:
    """One pen stroke as a device delivered it.

    Attributes
    ----------
    set : str
        One of :data:`SETS`.
    source : str
        Where it comes from (``<alphabet>/<character>/<file>.txt`` or ``penpartner``).
    index : int
        The stroke's index in its source.
    t : ndarray, shape (n,)
        Seconds, non-decreasing (as in the source: Omniglot's ms / 1000, the capture's host time).
    xy : ndarray, shape (n, 2)
        Canvas units (Omniglot) or mm (tablet), y up.
    canvas : float
        Width of the drawing area in the same units (for :data:`MIN_ARC`).
    """

    set: str
    source: str
    index: int
    t: np.ndarray
    xy: np.ndarray
    canvas: float

    @property
    def name(self) -> str:
        return f"{self.source}#{self.index}"


def clean(stroke: Stroke) -> Stroke:
    """Step 1's cleaning: the last of samples sharing a timestamp; no stale leading samples."""
    t, xy = np.asarray(stroke.t, np.float64), np.asarray(stroke.xy, np.float64)
    if t.shape[0] >= 2:
        keep = np.concatenate([np.diff(t) != 0, [True]])
        t, xy = t[keep], xy[keep]
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    nz = steps[steps > 0]
    if nz.size:
        limit = STALE_STEP * float(np.median(nz))
        first = 0
        while xy.shape[0] - first > 1 and np.linalg.norm(xy[first + 1] - xy[first]) > limit:
            first += 1
        t, xy = t[first:], xy[first:]
    return Stroke(stroke.set, stroke.source, stroke.index, t, xy, stroke.canvas)


def disqualification(stroke: Stroke) -> str | None:
    """Why a *cleaned* stroke does not qualify (``"<reason>: <figures>"``), or None if it does."""
    t, xy = stroke.t, stroke.xy
    if t.shape[0] < MIN_SAMPLES:
        return f"too few samples: {t.shape[0]} (< {MIN_SAMPLES})"
    if np.any(np.diff(t) < 0):
        k = int(np.argmax(np.diff(t) < 0))
        return f"time goes backwards: at sample {k + 1}"
    distinct = np.unique(xy, axis=0).shape[0]
    if distinct < MIN_DISTINCT:
        return f"too few distinct positions: {distinct} (< {MIN_DISTINCT})"
    if t[-1] - t[0] < MIN_SECONDS:
        return f"too short in time: {t[-1] - t[0]:.3f} s (< {MIN_SECONDS})"
    arc = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    need = MIN_ARC * stroke.canvas / OMNIGLOT_CANVAS
    if arc < need:
        return f"too short an arc: {arc:.1f} (< {need:.1f})"
    return None


# --------------------------------------------------------------------------- truth
def merge_points(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 2: consecutive equal positions as one point.

    Returns
    -------
    P : ndarray, shape (m, 2)
    tf, tl : ndarray, shape (m,)
        First and last time each point was reported, s.
    """
    xy = np.asarray(xy, np.float64)
    t = np.asarray(t, np.float64)
    new = np.concatenate([[True], np.any(xy[1:] != xy[:-1], axis=1)])
    first = np.nonzero(new)[0]
    last = np.concatenate([first[1:] - 1, [xy.shape[0] - 1]])
    return xy[first], t[first], t[last]


def sample_interval(t: np.ndarray) -> float:
    """``delta``: the median positive interval between samples, s."""
    d = np.diff(np.asarray(t, np.float64))
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.0


def leave_times(tf: np.ndarray, tl: np.ndarray, delta: float) -> np.ndarray:
    """Step 3: when the pen left each point, s (``max(tl_j, tf_{j+1} - delta)``; the last point: ``tl``)."""
    leave = np.array(tl, dtype=np.float64, copy=True)
    if leave.shape[0] > 1:
        leave[:-1] = np.maximum(tl[:-1], tf[1:] - delta)
    return leave


def choose_keys(P: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Step 4: indices of the key points (increasing) and their kinds."""
    P = np.asarray(P, np.float64)
    m = P.shape[0]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    kind: dict[int, str] = {}
    for q in range(1, ARC_EIGHTHS):
        j = int(np.argmin(np.abs(arc - arc[-1] * q / ARC_EIGHTHS)))
        if 0 < j < m - 1:
            kind[j] = "pass"
    c = CORNER_SPAN
    if m > 2 * c:
        j = np.arange(c, m - c)
        a = P[j] - P[j - c]
        b = P[j + c] - P[j]
        na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        ok = (na > 0) & (nb > 0)
        cos = np.where(ok, np.einsum("ij,ij->i", a, b) / np.where(ok, na * nb, 1.0), 1.0)
        turn = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        sharp = turn > CORNER_DEG
        r = 0
        while r < j.shape[0]:
            if not sharp[r]:
                r += 1
                continue
            e = r
            while e + 1 < j.shape[0] and sharp[e + 1]:
                e += 1
            best = r + int(np.argmax(turn[r:e + 1]))
            kind[int(j[best])] = "corner"
            r = e + 1
    kind[0] = "start"
    kind[m - 1] = "end"
    keys: list[int] = []
    for j in sorted(kind):
        if j == m - 1:
            while len(keys) > 1 and j - keys[-1] < MIN_KEY_GAP:
                keys.pop()
            keys.append(j)
        elif not keys or j - keys[-1] >= MIN_KEY_GAP:
            keys.append(j)
    return np.asarray(keys, dtype=np.int64), [kind[j] for j in keys]


def quantum(xy: np.ndarray) -> float:
    """The device's position step: the stroke's least non-zero step between samples (same unit as ``xy``)."""
    steps = np.linalg.norm(np.diff(np.asarray(xy, np.float64), axis=0), axis=1)
    nz = steps[steps > 0]
    return float(nz.min()) if nz.size else 0.0


def visit_truth(t: np.ndarray, xy: np.ndarray, samples: np.ndarray, delta: float,
                r: float) -> tuple[np.ndarray, np.ndarray]:
    """Step 5: each key's truth from the pen's visit to its point, and whether the point is visited again.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    xy : ndarray, shape (n, 2)
        Positions.
    samples : ndarray of int, shape (k,)
        Each key's first report (a sample index), increasing; the first key is the start, the last the end.
    delta : float
        The usual interval between samples, s (:func:`sample_interval`).
    r : float
        Radius of a visit, position units (the device's quantum, slightly enlarged).

    Returns
    -------
    truth : ndarray, shape (k,)
        Seconds, same origin as ``t``.
    revisited : ndarray of bool, shape (k,)
    """
    t = np.asarray(t, np.float64)
    xy = np.asarray(xy, np.float64)
    n = t.shape[0]
    leave = np.concatenate([np.maximum(t[:-1], t[1:] - delta), t[-1:]])
    k = len(samples)
    truth, again = np.empty(k), np.zeros(k, dtype=bool)
    for q, i0 in enumerate(np.asarray(samples).tolist()):
        d = np.linalg.norm(xy - xy[i0], axis=1)
        a = i0
        while a > 0 and d[a - 1] <= r:
            a -= 1
        b = i0
        while b < n - 1 and d[b + 1] <= r:
            b += 1
        if q == 0:  # the start: when the pen leaves its very first position
            e = i0
            while e < n - 1 and np.all(xy[e + 1] == xy[i0]):
                e += 1
            truth[q] = leave[e]
        elif q == k - 1:  # the end: when the pen first reports the last position
            truth[q] = t[i0]
        else:
            truth[q] = 0.5 * (t[a] + leave[b])
        far = d > 3.0 * r
        before, after = np.nonzero(far[:a])[0], np.nonzero(far[b + 1:])[0]
        again[q] = bool((before.size and np.any(d[: before[-1]] <= r))
                        or (after.size and np.any(d[b + 1 + after[0]:] <= r)))
    return truth, again


def key_truth(tf: np.ndarray, leave: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Step 5: when the pen was at each key, s (same origin as ``tf``)."""
    keys = np.asarray(keys)
    out = 0.5 * (tf[keys] + leave[keys])
    out[0] = leave[keys[0]]
    out[-1] = tf[keys[-1]]
    return out


# --------------------------------------------------------------------------- cases
@dataclass
class RealTake:
    """The take as ``bench_fidelity.dtw_key_times`` reads a take: ``t`` (n,) s, ``xy`` (n, 2) px."""

    t: np.ndarray
    xy: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])


@dataclass
class RealCase:
    """One real stroke as a scene, its take and the truth.

    Attributes
    ----------
    stroke : Stroke
        The cleaned stroke.
    scene, animation, target
        The one-node scene whose keys are the stroke's key points.
    motion : MotionPath
        Its dense motion path in the front view (:data:`MOTION_SAMPLES` samples).
    knots : ndarray, shape (k,)
        Old key times (free knots of the warp), s.
    key_points : ndarray, shape (k,)
        Indices of the keys among the stroke's merged points.
    kinds : ndarray of str, shape (k,)
    truth : ndarray, shape (k,)
        When the pen was at each key, s from the take's first sample.
    take : RealTake
    revisited : ndarray of bool, shape (k,)
        Keys whose point the pen visits again later (or visited earlier): an ambiguous truth.
    """

    stroke: Stroke
    scene: Scene
    animation: Animation
    target: Target
    motion: MotionPath
    knots: np.ndarray
    key_points: np.ndarray
    kinds: np.ndarray
    truth: np.ndarray
    take: RealTake
    revisited: np.ndarray

    @property
    def set(self) -> str:
        return self.stroke.set

    @property
    def name(self) -> str:
        return self.stroke.name

    def view_factory(self) -> Callable[[np.ndarray], View]:
        """``world path (m, 3) -> View``, as ``perftime retime`` builds it."""
        scene, anim = self.scene, self.animation
        return lambda world: make_view(scene, "front", world, W, H, anim)

    def retimed(self, method: str) -> np.ndarray:
        """The knots' new times (s from the take's first sample) when ``method`` retimes the scene to the take."""
        return retimed_knots(self.scene, self.animation, self.target, self.view_factory(), self.take.t,
                             self.take.xy, self.knots, method)


def make_case(stroke: Stroke) -> RealCase:
    """Steps 2-6 for a cleaned, qualifying stroke."""
    t, xy = stroke.t, stroke.xy
    P, tf, tl = merge_points(t, xy)
    keys, kinds = choose_keys(P)
    first = np.concatenate([[0], np.nonzero(np.any(xy[1:] != xy[:-1], axis=1))[0] + 1])  # each point's first report
    truth, revisited = visit_truth(t, xy, first[keys], sample_interval(t), 1.01 * quantum(xy))
    truth = truth - t[0]
    old = OLD_SPACING * np.arange(keys.shape[0])
    scene, anim, target = _one_node("Pen", Curve.from_keys(old, _xyz(P[keys]), Interp.BEZIER))
    key_times, knot_ok = warp_knots(scene, anim, target)
    if key_times.shape[0] != old.shape[0] or not np.allclose(key_times, old, rtol=0, atol=1e-9):
        raise RuntimeError(f"{stroke.name}: the scene's key times are not the ones given")
    vf = (lambda world: make_view(scene, "front", world, W, H, anim))
    motion = motion_path(scene, anim, target, vf, MOTION_SAMPLES)
    knots = key_times[knot_ok]
    idx = np.clip(np.searchsorted(motion.t, knots), 0, motion.t.shape[0] - 1)
    if not np.allclose(motion.t[idx], knots, rtol=0, atol=1e-9):
        raise RuntimeError(f"{stroke.name}: key times are not samples of the motion path")
    take = RealTake(t.copy(), motion.view.project(_xyz(xy)))
    return RealCase(stroke, scene, anim, target, motion, knots, keys[knot_ok],
                    np.asarray(kinds, dtype=object)[knot_ok], truth[knot_ok], take, revisited[knot_ok])


# --------------------------------------------------------------------------- sources
def load_omniglot(path: Path = OMNIGLOT_FILE) -> list[Stroke]:
    """The fixture's Omniglot strokes, as recorded (t in s, canvas units, y up)."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    out = []
    for rec in doc["strokes"]:
        a = np.asarray(rec["xyt"], dtype=np.float64)
        out.append(Stroke("omniglot-mouse", rec["source"], int(rec["stroke"]), a[:, 2] / 1000.0, a[:, :2].copy(),
                          OMNIGLOT_CANVAS))
    return out


def penpartner_strokes(path: Path = PENPARTNER_FILE) -> list[Stroke]:
    """The PenPartner capture's hover strokes: in-range, finite samples split at gaps > :data:`PEN_GAP`."""
    from capture.hid.pen import PenDecoder
    from capture.hid.profiles import find_profile
    from capture.hid.recording import read_capture
    from capture.samples import FLAG_IN_RANGE

    cap = read_capture(path)
    prof = find_profile(cap.vendor_id, cap.product_id)
    if prof is None:
        raise RuntimeError(f"{path}: no profile for {cap.vendor_id:04x}:{cap.product_id:04x}")
    s = PenDecoder([prof.pen_layout()]).decode(cap.reports, cap.times)
    keep = ((s["flags"] & FLAG_IN_RANGE) != 0) & np.isfinite(s["x"]) & np.isfinite(s["y"])
    t = np.asarray(s["t"][keep], np.float64)
    xy = np.column_stack([s["x"][keep], -np.asarray(s["y"][keep], np.float64)])  # y up
    cuts = np.nonzero(np.diff(t) > PEN_GAP)[0] + 1
    bounds = np.concatenate([[0], cuts, [t.shape[0]]])
    return [Stroke("penpartner-pen", "penpartner", i, t[a:b], xy[a:b], PENPARTNER_CANVAS)
            for i, (a, b) in enumerate(zip(bounds[:-1], bounds[1:]))]


def all_strokes(sets: tuple[str, ...] = SETS) -> list[Stroke]:
    """Every stroke of the given sets, cleaned, qualifying ones only, in fixture order."""
    raw: list[Stroke] = []
    if "omniglot-mouse" in sets:
        raw += load_omniglot()
    if "penpartner-pen" in sets:
        raw += penpartner_strokes()
    out = []
    for s in raw:
        c = clean(s)
        if disqualification(c) is None:
            out.append(c)
    return out


# --------------------------------------------------------------------------- the fixture
def parse_omniglot(text: str) -> list[list[list[float]]]:
    """An Omniglot stroke file (``START``, ``x,y,t`` lines, ``BREAK`` after each stroke) as strokes of [x, y, t]."""
    strokes: list[list[list[float]]] = []
    cur: list[list[float]] = []
    for line in text.splitlines():
        line = line.strip()
        if line == "START":
            cur = []
        elif line == "BREAK":
            strokes.append(cur)
            cur = []
        elif line:
            x, y, t = line.split(",")
            cur.append([float(x), float(y), int(t) if t.strip().lstrip("-").isdigit() else float(t)])
    if cur:
        strokes.append(cur)
    return strokes


def sample_omniglot(zips: dict[str, bytes], per_zip: int = SAMPLE_PER_ZIP, seed: int = SAMPLE_SEED) -> tuple[list[dict], dict]:
    """The fixture's sample: ``per_zip`` qualifying strokes drawn from each zip with one seeded generator.

    Zips in sorted order; from each, ``per_zip`` of its qualifying strokes not drawn before, without
    replacement.

    Returns the records (zip order, then file order) and counts of strokes seen and skipped, per reason.
    """
    rng = np.random.default_rng(seed)
    records: list[dict] = []
    counts: dict[str, int] = {}
    for zname in sorted(zips):
        zf = zipfile.ZipFile(io.BytesIO(zips[zname]))
        pool = []
        for member in sorted(zf.namelist()):
            if not member.endswith(".txt") or "__MACOSX" in member:
                continue
            source = "/".join(member.split("/")[1:])  # <alphabet>/<character>/<file>.txt
            for i, xyt in enumerate(parse_omniglot(zf.read(member).decode("utf-8"))):
                counts["strokes"] = counts.get("strokes", 0) + 1
                if len(xyt) < 2:
                    counts["fewer than 2 samples"] = counts.get("fewer than 2 samples", 0) + 1
                    continue
                a = np.asarray(xyt, dtype=np.float64)
                s = clean(Stroke("omniglot-mouse", source, i, a[:, 2] / 1000.0, a[:, :2], OMNIGLOT_CANVAS))
                why = disqualification(s)
                if why is not None:
                    reason = why.split(":")[0]
                    counts[reason] = counts.get(reason, 0) + 1
                    continue
                pool.append({"zip": zname.rsplit("/", 1)[-1], "source": source, "stroke": i, "xyt": xyt})
        counts[f"qualifying in {zname.rsplit('/', 1)[-1]}"] = len(pool)
        # the two small splits share alphabets (Greek and Latin, the same files): a stroke drawn from one
        # zip is not drawn again from the other
        taken = {(r["source"], r["stroke"]) for r in records}
        fresh = [r for r in pool if (r["source"], r["stroke"]) not in taken]
        counts[f"also drawn from an earlier zip, in {zname.rsplit('/', 1)[-1]}"] = len(pool) - len(fresh)
        pick = np.sort(rng.choice(len(fresh), size=min(per_zip, len(fresh)), replace=False))
        records += [fresh[int(k)] for k in pick]
    return records, counts


def write_fixture(records: list[dict], path: Path = OMNIGLOT_FILE, meta: dict | None = None) -> None:
    """One stroke a line, numbers as in the source files."""
    lines = ["{", f' "meta": {json.dumps(meta or {}, sort_keys=True)},', ' "strokes": [']
    for k, r in enumerate(records):
        lines.append("  " + json.dumps(r, separators=(",", ":")) + ("," if k < len(records) - 1 else ""))
    lines += [" ]", "}", ""]
    Path(path).write_text("\n".join(lines), encoding="utf-8")


def rebuild(repo: Path) -> None:
    """Rebuild :data:`OMNIGLOT_FILE` from a git directory of github.com/brendenlake/omniglot."""
    import subprocess

    commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], check=True, capture_output=True,
                            text=True).stdout.strip()
    zips = {z: subprocess.run(["git", "-C", str(repo), "show", f"HEAD:{z}"], check=True, capture_output=True).stdout
            for z in OMNIGLOT_ZIPS}
    records, counts = sample_omniglot(zips)
    meta = {"source": "https://github.com/brendenlake/omniglot", "commit": commit, "zips": list(OMNIGLOT_ZIPS),
            "per_zip": SAMPLE_PER_ZIP, "seed": SAMPLE_SEED, "licence": "MIT (LICENSE.omniglot.MIT)",
            "units": "x, y: Omniglot motor space (image pixels of the 105x105 canvas, y negated: up); t: ms"}
    write_fixture(records, OMNIGLOT_FILE, meta)
    print(f"{OMNIGLOT_FILE}: {len(records)} strokes, {OMNIGLOT_FILE.stat().st_size} bytes")
    for k, v in counts.items():
        print(f"  {k}: {v}")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="Rebuild the Omniglot stroke fixture (see the module docstring).")
    ap.add_argument("--rebuild", metavar="GIT_DIR", required=True, type=Path,
                    help="a clone (or bare git directory) of github.com/brendenlake/omniglot")
    args = ap.parse_args()
    if not args.rebuild.exists():
        ap.error(f"--rebuild {args.rebuild}: no such directory")
    rebuild(args.rebuild)
