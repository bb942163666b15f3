"""Regenerate the four scenes of the paper's study (Terra & Metoyer 2007, section 6).

Run from the repository root:  python recordings/study/make_study.py

Each scene is written as glTF 2.0 (``NAME.gltf`` + ``NAME.bin``, with pygltflib)
keyed with an *arbitrary, even* initial timing (as the study handed its subjects),
and a ``NAME.json`` beside it holding the *desired* timing of every key (the
timing the subjects were asked to give it), the target, the view and where the
desired timing comes from.  See PROVENANCE.txt for how each follows the paper.

Curves are cubic Hermite (glTF CUBICSPLINE) with tangents in units per second of
the initial timing; every value is rounded to float32 before the JSON's desired
times are computed, so what a loader reads is what the timing was derived from.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

FPS = 24.0
VIEWPORT = (1280, 720)
G = 9.81  # m/s^2: the ball falls as a ball does


def f32(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).astype(np.float32).astype(np.float64)


@dataclass
class Track:
    """One animated property: ``path`` of a node, keys ``times`` (k,), ``values`` (k, d), slopes (k, d) per s."""

    path: str
    times: np.ndarray
    values: np.ndarray
    slope_in: np.ndarray
    slope_out: np.ndarray


@dataclass
class NodeSpec:
    name: str
    parent: int | None = None
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mesh: tuple[np.ndarray, np.ndarray, tuple[float, float, float]] | None = None  # points, triangles, colour
    tracks: list[Track] = field(default_factory=list)


@dataclass
class StudyScene:
    name: str
    title: str
    nodes: list[NodeSpec]
    target: str
    view: str
    desired: np.ndarray
    desired_source: str
    paper: str
    extra: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- meshes
def sphere(r: float, nu: int = 16, nv: int = 10) -> tuple[np.ndarray, np.ndarray]:
    u = np.linspace(0, 2 * np.pi, nu + 1)
    v = np.linspace(0, np.pi, nv + 1)
    uu, vv = np.meshgrid(u, v)
    pts = np.column_stack([(r * np.sin(vv) * np.cos(uu)).ravel(), (r * np.cos(vv)).ravel(),
                           (r * np.sin(vv) * np.sin(uu)).ravel()])
    w = nu + 1
    tri = []
    for j in range(nv):
        for i in range(nu):
            a, b, c, d = j * w + i, j * w + i + 1, (j + 1) * w + i, (j + 1) * w + i + 1
            tri += [a, c, b, b, c, d]
    return pts, np.array(tri)


def prism(r: float, y0: float, y1: float, sides: int = 6, tip: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A ``sides``-gon prism along y from ``y0`` to ``y1`` (a pencil's body), optionally a cone to ``tip``."""
    a = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.column_stack([r * np.cos(a), np.zeros(sides), r * np.sin(a)])
    lo, hi = ring + [0, y0, 0], ring + [0, y1, 0]
    pts = [lo, hi, [[0, y0, 0]], [[0, tip if tip is not None else y1, 0]]]
    pts = np.vstack(pts)
    c0, c1 = 2 * sides, 2 * sides + 1
    tri = []
    for i in range(sides):
        j = (i + 1) % sides
        tri += [i, sides + i, j, j, sides + i, sides + j, c0, i, j, c1, sides + j, sides + i]
    return pts, np.array(tri)


def disc(r: float, n: int = 24) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pts = np.vstack([[[0, 0, 0]], np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(n)])])
    tri = []
    for i in range(n):
        tri += [0, 1 + i, 1 + (i + 1) % n]
    return pts, np.array(tri)


# --------------------------------------------------------------------------- helpers
def catmull_rom(t: np.ndarray, v: np.ndarray, ends_zero: bool = False) -> np.ndarray:
    """Slopes (k, d) per second: central differences inside, one-sided (or zero) at the ends."""
    m = np.zeros_like(v)
    m[1:-1] = (v[2:] - v[:-2]) / (t[2:] - t[:-2])[:, None]
    if not ends_zero:
        m[0] = (v[1] - v[0]) / (t[1] - t[0])
        m[-1] = (v[-1] - v[-2]) / (t[-1] - t[-2])
    return m


def quat(axis: tuple[float, float, float], deg: float) -> np.ndarray:
    ax = np.asarray(axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    h = np.deg2rad(deg) / 2
    return np.concatenate([ax * np.sin(h), [np.cos(h)]])


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


def even_times(k: int, spacing: float) -> np.ndarray:
    return f32(np.arange(k) * spacing)


# --------------------------------------------------------------------------- the four scenes
def bounce_scene() -> StudyScene:
    """A ball bouncing five times across the floor, diagonally in depth (3-D)."""
    heights = np.array([2.0, 0.0, 1.45, 0.0, 1.05, 0.0, 0.75, 0.0, 0.5, 0.0, 0.32])
    k = heights.shape[0]
    t = even_times(k, 0.5)
    r = 0.25
    x = np.linspace(-3.0, 3.0, k)
    z = np.linspace(-1.5, 1.5, k)
    P = f32(np.column_stack([x, heights + r, z]))
    vin = np.zeros((k, 3))
    vout = np.zeros((k, 3))
    span = t[-1] - t[0]
    vin[:, 0] = vout[:, 0] = (x[-1] - x[0]) / span
    vin[:, 2] = vout[:, 2] = (z[-1] - z[0]) / span
    for i in range(1, k, 2):  # contacts: the ball arrives falling and leaves rising (a V)
        vin[i, 1] = -2.0 * heights[i - 1] / 0.5
        vout[i, 1] = 2.0 * heights[i + 1] / 0.5 if i + 1 < k else 0.0
    # desired: free fall between apex (h) and contact, t = sqrt(2 h / g), and back up
    seg = []
    for i in range(k - 1):
        h = max(heights[i], heights[i + 1])
        seg.append(np.sqrt(2 * h / G))
    desired = np.concatenate([[0.0], np.cumsum(seg)])
    floor = (np.array([[-4, 0, -2.5], [4, 0, -2.5], [4, 0, 2.5], [-4, 0, 2.5]]), np.array([0, 2, 1, 0, 3, 2]),
             (0.55, 0.55, 0.55))
    pts, tri = sphere(r)
    nodes = [NodeSpec("Ball", translation=tuple(P[0]), mesh=(pts, tri, (0.8, 0.1, 0.1)),
                      tracks=[Track("translation", t, P, f32(vin), f32(vout))]),
             NodeSpec("Floor", mesh=floor)]
    return StudyScene("bounce", "a ball bouncing five times (3-D)", nodes, "Ball", "orbit:30,15", desired,
                      "physics: apex to floor takes sqrt(2 h / g), g = 9.81 m/s^2, heights in metres",
                      "Table 1/2 'bouncing ball': a ball bouncing five times in 3-D")


def _letter(points: list[list[float]], t0: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray(points, dtype=float)
    return np.column_stack([p, np.zeros(len(p))]), t0 + np.arange(len(p)) * spacing


def osu_scene() -> StudyScene:
    """O, S, U written one after another; between letters the pen travels off the paper."""
    from capture.performer import natural_times

    a = np.deg2rad(np.arange(90, 451, 90))
    O = np.column_stack([-3.0 + 0.75 * np.cos(a), 0.75 * np.sin(a)])
    S = np.array([[0.5, 0.5], [0.0, 0.75], [-0.5, 0.4], [0.0, 0.0], [0.5, -0.4], [0.0, -0.75], [-0.5, -0.5]])
    U = np.array([[2.4, 0.75], [2.4, -0.25], [3.0, -0.75], [3.6, -0.25], [3.6, 0.75]])
    letters = [O, S, U]
    spacing = 0.4
    P = np.vstack([np.column_stack([L, np.zeros(len(L))]) for L in letters])
    k = P.shape[0]
    t = even_times(k, spacing)
    vin = np.zeros((k, 3))
    vout = np.zeros((k, 3))
    starts = np.cumsum([0] + [len(L) for L in letters])  # first key of each letter: 0, 5, 12; ends 4, 11, 16
    lifts = []
    for li, L in enumerate(letters):
        s, e = starts[li], starts[li + 1]
        tt = t[s:e]
        if li == 0:  # the O: a circle's own tangents (counter-clockwise from the top)
            w = (np.pi / 2) / spacing
            m = np.column_stack([-0.75 * np.sin(a) * w, 0.75 * np.cos(a) * w, np.zeros(5)])
        else:
            m = catmull_rom(tt, P[s:e])
            m[:, 2] = 0
        vin[s:e] = m
        vout[s:e] = m
        if li + 1 < len(letters):  # the pen lift: up off the paper (z) and across to the next letter
            nxt = starts[li + 1]
            d = P[nxt] - P[e - 1]
            lift = d / spacing
            vout[e - 1] = [lift[0], lift[1], 2.0]
            vin[nxt] = [lift[0], lift[1], -2.0]
            lifts.append([int(e - 1), int(nxt)])
    P = f32(P)
    # desired: a writer's timing -- the two-thirds power law within a letter (natural_times), 1.0 / 1.3 / 1.0 s
    # per letter, and 0.45 s for each lift (off the paper: no power law; the pen moves in the air)
    desired = np.zeros(k)
    durs = [1.0, 1.3, 1.0]
    clock = 0.0
    for li, L in enumerate(letters):
        s, e = starts[li], starts[li + 1]
        from retime.curves import Curve

        c = Curve.from_hermite(t[s:e], P[s:e], f32(vin[s:e]), f32(vout[s:e]))
        tt = np.linspace(t[s], t[e - 1], 2000)
        tt = np.unique(np.concatenate([tt, t[s:e]]))
        pts = c.evaluate(tt)[:, :2]
        idx = np.searchsorted(tt, t[s:e])
        desired[s:e] = clock + natural_times(pts, idx, durs[li])
        clock = desired[e - 1] + 0.45
    nodes = [NodeSpec("Pen", translation=tuple(P[0]), mesh=(*sphere(0.06, 10, 6), (0.1, 0.1, 0.6)),
                      tracks=[Track("translation", t, P, f32(vin), f32(vout))]),
             NodeSpec("Paper", mesh=(np.array([[-4.2, -1.2, -0.01], [4.2, -1.2, -0.01], [4.2, 1.2, -0.01],
                                               [-4.2, 1.2, -0.01]]), np.array([0, 1, 2, 0, 2, 3]), (0.95, 0.95, 0.9)))]
    return StudyScene("osu", "the letters O S U, with pen lifts", nodes, "Pen", "front", desired,
                      "handwriting: keys within a letter at the two-thirds power law's pace (capture.performer."
                      "natural_times), O 1.0 s, S 1.3 s, U 1.0 s, each pen lift 0.45 s",
                      "Table 1/2 'OSU': the letters O, S, U written out, with pen lifts between letters",
                      {"pen_lifts": lifts, "letters": {"O": [0, 4], "S": [5, 11], "U": [12, 16]}})


def pencil_scene() -> StudyScene:
    """A pencil-shaped character that looks up, around and back down (a body and a head, rotations only)."""
    t = even_times(7, 0.5)
    # (body bend about x, deg; head pitch about x, deg; head yaw about y, deg) per key
    poses = np.array([[0, 0, 0],      # at rest, looking ahead
                      [-12, -30, 0],  # looks up
                      [-12, -35, 65],  # up and round to its left
                      [-8, -25, 10],   # sweeps back through the middle, still up
                      [-12, -35, -65],  # round to its right
                      [5, 10, -20],    # back, and down
                      [15, 35, 0]])    # looking down at its feet
    body = np.array([quat((1, 0, 0), b) for b, _, _ in poses])
    head = np.array([qmul(quat((0, 1, 0), yw), quat((1, 0, 0), p)) for _, p, yw in poses])
    for q in (body, head):
        for i in range(1, len(q)):
            if np.dot(q[i], q[i - 1]) < 0:
                q[i] = -q[i]
    body, head = f32(body), f32(head)
    mb = f32(catmull_rom(t, body, ends_zero=True))
    mh = f32(catmull_rom(t, head, ends_zero=True))
    body_mesh = prism(0.18, 0.0, 1.6)
    head_mesh = prism(0.18, 0.0, 0.35, tip=0.6)
    nodes = [NodeSpec("Body", mesh=(*body_mesh, (0.95, 0.75, 0.1)), tracks=[Track("rotation", t, body, mb, mb)]),
             NodeSpec("Head", parent=0, translation=(0.0, 1.6, 0.0), mesh=(*head_mesh, (0.85, 0.65, 0.45)),
                      tracks=[Track("rotation", t, head, mh, mh)])]
    # desired: an animator's acting beats -- a quick look up, a slow look round, a settle, a drop
    desired = np.array([0.0, 0.35, 1.25, 1.7, 2.45, 2.95, 3.35])
    return StudyScene("pencil", "a pencil that looks up, around and back down", nodes, "Head@0,0.2,0.35",
                      "orbit:35,20", desired,
                      "acting beats chosen for the study scene (quick look up 0.35 s, slow look round 0.9 and 0.75 s, "
                      "settle, drop); a point on the front of the head is the target",
                      "Table 1/2 'pencil': a pencil-shaped character looking up, around and back down (3-D, a hierarchy)")


#: "Jingle bells, jingle bells, jingle all the way": (syllable, onset in beats)
JINGLE = [("Jin", 0.0), ("gle", 0.5), ("bells,", 1.0), ("jin", 2.0), ("gle", 2.5), ("bells,", 3.0),
          ("jin", 4.0), ("gle", 4.5), ("all", 5.0), ("the", 5.5), ("way", 6.0)]
BPM = 120.0


def jingle_scene() -> StudyScene:
    """A circle bouncing from syllable to syllable of the song's line, on the beat."""
    # syllables laid out as text (0.22 units per character), the circle lands on each syllable's middle
    cx, xs = -5.0, []
    for syl, _ in JINGLE:
        w = 0.22 * len(syl)
        xs.append(cx + w / 2)
        cx += w + (0.22 if syl.endswith((",", "e", "s", "l", "y")) and syl not in ("Jin", "jin") else 0.05)
    xs = np.array(xs)
    beat = 60.0 / BPM
    onset = np.array([b for _, b in JINGLE]) * beat
    r = 0.2
    # keys: an apex before the first syllable, then contact, apex, contact, ...
    px, py, tt = [xs[0] - 0.4], [1.0 + r], [onset[0] - beat / 2]
    for i in range(len(xs)):
        px.append(xs[i]); py.append(r); tt.append(onset[i])
        if i + 1 < len(xs):
            gap = onset[i + 1] - onset[i]
            px.append(0.5 * (xs[i] + xs[i + 1])); py.append(r + 0.45 * gap / beat * 1.2); tt.append(onset[i] + gap / 2)
    px, py = np.array(px), np.array(py)
    desired = np.array(tt) - tt[0]
    k = px.shape[0]
    t = even_times(k, 0.3)
    P = f32(np.column_stack([px, py, np.zeros(k)]))
    vin = np.zeros((k, 3))
    vout = np.zeros((k, 3))
    h = 0.3
    for i in range(k):
        prev_x = px[i - 1] if i > 0 else px[i]
        next_x = px[i + 1] if i + 1 < k else px[i]
        vin[i, 0] = (px[i] - prev_x) / h
        vout[i, 0] = (next_x - px[i]) / h
        if i > 0 and py[i] < py[i - 1]:  # a contact: falling in, rising out
            vin[i, 1] = -2 * (py[i - 1] - py[i]) / h
        if i + 1 < k and py[i] < py[i + 1]:
            vout[i, 1] = 2 * (py[i + 1] - py[i]) / h
    vin[0, 0] = vout[0, 0]
    vout[-1, 0] = vin[-1, 0]
    nodes = [NodeSpec("Circle", translation=tuple(P[0]), mesh=(*disc(r), (0.2, 0.5, 0.9)),
                      tracks=[Track("translation", t, P, f32(vin), f32(vout))])]
    return StudyScene("jingle", "a circle bouncing over the words of 'Jingle Bells'", nodes, "Circle", "front",
                      desired, f"the song's rhythm at {BPM:g} bpm: a contact on each syllable's onset "
                      "(eighth, eighth, quarter; eighth, eighth, quarter; four eighths, then 'way'), "
                      "an apex halfway between, the first apex half a beat before 'Jin'",
                      "Table 1/2 'Jingle Bells': a circle bouncing over the words of a song line in rhythm",
                      {"syllables": [s for s, _ in JINGLE], "onsets_beats": [b for _, b in JINGLE], "bpm": BPM,
                       "syllable_x": [float(v) for v in xs]})


SCENES = (bounce_scene, osu_scene, pencil_scene, jingle_scene)


# --------------------------------------------------------------------------- writing
def write_gltf(sc: StudyScene, out: Path) -> None:
    import pygltflib as g

    data = bytearray()
    views: list = []
    accessors: list = []

    def add(arr: np.ndarray, ctype: int, atype: str, minmax: bool = False) -> int:
        raw = np.ascontiguousarray(arr).tobytes()
        while len(data) % 4:
            data.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(data), byteLength=len(raw)))
        data.extend(raw)
        count = {"SCALAR": arr.size, "VEC3": arr.size // 3, "VEC4": arr.size // 4}[atype]
        kw = {}
        if minmax:
            a2 = arr.reshape(count, -1)
            kw = dict(min=a2.min(0).astype(float).tolist(), max=a2.max(0).astype(float).tolist())
        accessors.append(g.Accessor(bufferView=len(views) - 1, componentType=ctype, count=count, type=atype, **kw))
        return len(accessors) - 1

    meshes, materials, nodes, samplers, channels = [], [], [], [], []
    for ni, n in enumerate(sc.nodes):
        node = g.Node(name=n.name, translation=[float(v) for v in n.translation])
        if n.mesh is not None:
            pts, tri, colour = n.mesh
            pa = add(pts.astype(np.float32), g.FLOAT, "VEC3", minmax=True)
            ia = add(tri.astype(np.uint16), g.UNSIGNED_SHORT, "SCALAR")
            materials.append(g.Material(name=f"{n.name}Colour", doubleSided=True,
                                        pbrMetallicRoughness=g.PbrMetallicRoughness(baseColorFactor=[*colour, 1.0])))
            meshes.append(g.Mesh(name=f"{n.name}Mesh", primitives=[
                g.Primitive(attributes=g.Attributes(POSITION=pa), indices=ia, material=len(materials) - 1)]))
            node.mesh = len(meshes) - 1
        children = [ci for ci, c in enumerate(sc.nodes) if c.parent == ni]
        if children:
            node.children = children
        nodes.append(node)
        for tr in n.tracks:
            ta = add(tr.times.astype(np.float32), g.FLOAT, "SCALAR", minmax=True)
            cs = np.stack([tr.slope_in, tr.values, tr.slope_out], axis=1).astype(np.float32)  # (k, 3, d)
            oa = add(cs, g.FLOAT, "VEC4" if tr.path == "rotation" else "VEC3")
            samplers.append(g.AnimationSampler(input=ta, output=oa, interpolation="CUBICSPLINE"))
            channels.append(g.AnimationChannel(sampler=len(samplers) - 1,
                                               target=g.AnimationChannelTarget(node=ni, path=tr.path)))
    roots = [i for i, n in enumerate(sc.nodes) if n.parent is None]
    gl = g.GLTF2(
        asset=g.Asset(version="2.0", generator="pygltflib (perftime recordings/study/make_study.py)"),
        scene=0, scenes=[g.Scene(name=sc.title, nodes=roots)], nodes=nodes, meshes=meshes, materials=materials,
        animations=[g.Animation(name=sc.name, samplers=samplers, channels=channels)],
        accessors=accessors, bufferViews=views,
        buffers=[g.Buffer(byteLength=len(data), uri=out.with_suffix(".bin").name)],
    )
    out.with_suffix(".bin").write_bytes(bytes(data))
    gl.save_json(str(out))


def write_timing(sc: StudyScene, out: Path) -> None:
    initial = sorted({float(v) for n in sc.nodes for tr in n.tracks for v in tr.times})
    if len(initial) != len(sc.desired):
        raise RuntimeError(f"{sc.name}: {len(initial)} key times but {len(sc.desired)} desired times")
    doc = {
        "scene": f"{sc.name}.gltf",
        "title": sc.title,
        "target": sc.target,
        "view": sc.view,
        "viewport": list(VIEWPORT),
        "fps": FPS,
        "initial_times": [round(v, 6) for v in initial],
        "desired_times": [round(float(v), 6) for v in sc.desired],
        "desired_source": sc.desired_source,
        "paper": sc.paper,
        **sc.extra,
    }
    out.write_text(json.dumps(doc, indent=1) + "\n")


def main() -> None:
    for make in SCENES:
        sc = make()
        write_gltf(sc, HERE / f"{sc.name}.gltf")
        write_timing(sc, HERE / f"{sc.name}.json")
        print(f"{sc.name}: {len(sc.desired)} keys, desired {sc.desired[-1]:.3f} s")
    print("wrote", HERE)


if __name__ == "__main__":
    main()
