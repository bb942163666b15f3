"""Reading the native scene format: JSON to a validated :class:`~retime.scene.Scene`.

Every problem raises :class:`retime.errors.SceneError` naming the file, the
JSON location and what was expected.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from retime.curves import Curve, Interp
from retime.errors import CurveError, SceneError
from retime.scene import PATHS, Animation, Camera, Channel, Node, Scene, Target
from scenefiles.native.schema import (
    ANIM_FIELDS,
    CAMERA_FIELDS,
    CAMERA_TYPES,
    CHANNEL_FIELDS,
    DIM,
    INDEX_REF,
    INTERP_CODES,
    KEY_FIELDS,
    MODE_CODES,
    NODE_FIELDS,
    QUAT_TOL,
    TARGET_FIELDS,
    TOP_FIELDS,
    FORMAT,
    VERSION,
    loc_field,
    loc_index,
    default_handles,
)


# ============================================================== JSON parsing
class _Obj(dict):
    """A JSON object that remembers which of its keys were repeated."""

    dups: tuple[str, ...] = ()


def _object_hook(pairs: list[tuple[str, Any]]) -> _Obj:
    o = _Obj()
    dups = []
    for k, v in pairs:
        if k in o:
            dups.append(k)
        o[k] = v
    o.dups = tuple(dups)
    return o


def _plain(x: Any) -> Any:
    """Deep copy of parsed JSON with plain dicts and lists."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _show(x: Any, limit: int = 60) -> str:
    """Short rendering of a JSON value for messages."""
    if isinstance(x, float):
        return repr(x)
    try:
        s = json.dumps(_plain(x), ensure_ascii=False)
    except (TypeError, ValueError):
        s = repr(x)
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _type_name(x: Any) -> str:
    if x is None:
        return "null"
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, (int, float)):
        return "a number"
    if isinstance(x, str):
        return "a string"
    if isinstance(x, (list, tuple)):
        return "an array"
    if isinstance(x, dict):
        return "an object"
    return f"a {type(x).__name__}"



# =================================================================== reading
class _Reader:
    """Validating converter from parsed JSON to a :class:`Scene`."""

    def __init__(self, source: str) -> None:
        self.source = source

    # ---------------------------------------------------------- primitives
    def error(self, loc: str, msg: str) -> SceneError:
        return SceneError(f"{self.source}: {loc}: {msg}" if loc else f"{self.source}: {msg}")

    def obj(self, x: Any, loc: str, what: str, fields: tuple[str, ...], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(x, dict):
            raise self.error(loc, f"expected {what} (a JSON object), got {_type_name(x)} {_show(x)}")
        dups = getattr(x, "dups", ())
        if dups:
            raise self.error(loc_field(loc, dups[0]), "given twice; each field may appear once")
        for k in x:
            if not isinstance(k, str):
                raise self.error(loc, f"field name {k!r} is not a string")
            if k not in fields and not k.startswith("_"):
                allowed = ", ".join(repr(f) for f in fields)
                raise self.error(
                    loc_field(loc, k),
                    f"unknown field in {what}; expected one of {allowed} (fields starting with '_' are comments)",
                )
        for k in required:
            if k not in x:
                raise self.error(loc, f"{what} is missing the required field {k!r}")
        return x

    def num(self, x: Any, loc: str, what: str = "a number") -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float, np.floating, np.integer)):
            raise self.error(loc, f"expected {what}, got {_type_name(x)} {_show(x)}")
        try:
            v = float(x)
        except OverflowError:
            raise self.error(loc, f"{_show(x)} is too large for a 64-bit float") from None
        if not np.isfinite(v):
            raise self.error(loc, f"{_show(x)} is not a finite number")
        return v

    def array(self, x: Any, loc: str, what: str) -> list:
        if isinstance(x, np.ndarray):
            x = x.tolist()
        if not isinstance(x, (list, tuple)):
            raise self.error(loc, f"expected {what} (a JSON array), got {_type_name(x)} {_show(x)}")
        return list(x)

    def vec(self, x: Any, loc: str, n: int | None, what: str) -> list[float]:
        a = self.array(x, loc, what)
        if n is not None and len(a) != n:
            raise self.error(loc, f"expected {what}, got {len(a)} number(s) {_show(a)}")
        return [self.num(v, loc_index(loc, i)) for i, v in enumerate(a)]

    def string(self, x: Any, loc: str, what: str = "a string") -> str:
        if not isinstance(x, str):
            raise self.error(loc, f"expected {what}, got {_type_name(x)} {_show(x)}")
        return x

    def integer(self, x: Any, loc: str, what: str) -> int:
        if isinstance(x, bool) or not isinstance(x, (int, np.integer, float)):
            raise self.error(loc, f"expected {what}, got {_type_name(x)} {_show(x)}")
        if isinstance(x, float) and not x.is_integer():
            raise self.error(loc, f"expected {what}, got {_show(x)}")
        return int(x)

    def choice(self, x: Any, loc: str, options: tuple[str, ...]) -> str:
        opts = " or ".join(repr(o) for o in options)
        if not isinstance(x, str) or x not in options:
            raise self.error(loc, f"{_show(x)} is not allowed; expected {opts}")
        return x

    def ref(self, x: Any, loc: str, names: list[str], what: str) -> int:
        """Resolve a reference by name, or ``"#N"`` for the N-th (0-based) entry."""
        if not isinstance(x, str):
            raise self.error(loc, f"expected the name of a {what} (a string, or '#N' for the N-th), got {_show(x)}")
        m = INDEX_REF.match(x)
        if m:
            i = int(m.group(1))
            if i >= len(names):
                raise self.error(loc, f"{x!r}: there is no {what} #{i}; the file has {len(names)} (numbered from #0)")
            return i
        hits = [i for i, n in enumerate(names) if n == x]
        if not hits:
            known = ", ".join(repr(n) for n in names[:20]) + (", ..." if len(names) > 20 else "")
            raise self.error(loc, f"no {what} named {x!r}; the {what}s are {known or 'none'}")
        if len(hits) > 1:
            where = " and ".join(f"#{i}" for i in hits[:3])
            raise self.error(loc, f"{len(hits)} {what}s are named {x!r} ({where}); refer to one as {'#%d' % hits[0]!r}")
        return hits[0]

    def quat(self, q: list[float], loc: str) -> None:
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > QUAT_TOL:
            raise self.error(loc, f"rotation {_show(q)} has length {norm:.6g}; rotations are unit quaternions [x, y, z, w]")

    # --------------------------------------------------------------- scene
    def scene(self, d: Any) -> Scene:
        if not isinstance(d, dict):
            raise self.error("", f"expected a JSON object at the top level, got {_type_name(d)}")
        if "format" not in d:
            hint = " (this looks like glTF; load it with the glTF loader)" if "asset" in d else ""
            raise self.error(
                "", f"missing the field 'format'; a perftime scene begins {{\"format\": \"{FORMAT}\", \"version\": {VERSION}, ...}}{hint}"
            )
        if d["format"] != FORMAT:
            raise self.error("format", f"{_show(d['format'])} is not {FORMAT!r}; this is not a perftime scene file")
        if "version" not in d:
            raise self.error("", f"missing the field 'version'; this perftime writes version {VERSION}")
        v = d["version"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise self.error("version", f"{_show(v)} is not a format version; expected a whole number, {VERSION} for this perftime")
        if v > VERSION:
            raise self.error(
                "version",
                f"this file is perftime scene format version {v}, written by a newer perftime; "
                f"this perftime reads version {VERSION} only. Upgrade perftime to read it.",
            )
        self.obj(d, "", "a perftime scene", TOP_FIELDS, required=("nodes",))

        cam_list = self.array(d.get("cameras", []), "cameras", "a list of cameras")
        cameras = [self.camera(c, loc_index("cameras", i)) for i, c in enumerate(cam_list)]
        cam_names = [c.name for c in cameras]

        node_list = self.array(d["nodes"], "nodes", "a list of nodes")
        raw_nodes = []
        for i, nd in enumerate(node_list):
            loc = loc_index("nodes", i)
            self.obj(nd, loc, "a node", NODE_FIELDS, required=("name",))
            raw_nodes.append(nd)
        names = [self.string(nd["name"], loc_field(loc_index("nodes", i), "name")) for i, nd in enumerate(raw_nodes)]
        nodes = [self.node(nd, loc_index("nodes", i), names, cam_names) for i, nd in enumerate(raw_nodes)]
        for i, nd in enumerate(nodes):
            if nd.parent == i:
                raise self.error(loc_field(loc_index("nodes", i), "parent"), f"node {nd.name!r} is its own parent")
        for i in range(len(nodes)):
            seen = []
            j: int | None = i
            while j is not None:
                if j in seen:
                    cyc = " -> ".join(repr(nodes[k].name) for k in seen[seen.index(j):] + [j])
                    raise self.error(loc_field(loc_index("nodes", i), "parent"), f"the node hierarchy has a cycle: {cyc}")
                seen.append(j)
                j = nodes[j].parent

        anim_list = self.array(d.get("animations", []), "animations", "a list of animations")
        animations = [self.animation(a, loc_index("animations", i), names, nodes) for i, a in enumerate(anim_list)]

        meta: dict = {"source": self.source}
        if "targets" in d:
            meta["targets"] = self.targets(d["targets"], "targets", names)
        if "extras" in d:
            ex = d["extras"]
            self.obj(ex, "extras", "free-form data", tuple(ex) if isinstance(ex, dict) else ())
            meta["extras"] = _plain(ex)
        return Scene(nodes=nodes, animations=animations, cameras=cameras, meta=meta)

    def camera(self, c: Any, loc: str) -> Camera:
        self.obj(c, loc, "a camera", CAMERA_FIELDS, required=("name",))
        dflt = Camera(name="")
        kw: dict[str, Any] = {"name": self.string(c["name"], loc_field(loc, "name"))}
        kw["type"] = self.choice(c.get("type", dflt.type), loc_field(loc, "type"), CAMERA_TYPES)
        for f in ("yfov", "znear", "xmag", "ymag"):
            kw[f] = self.num(c.get(f, getattr(dflt, f)), loc_field(loc, f))
        for f in ("aspect", "zfar"):
            x = c.get(f, getattr(dflt, f))
            kw[f] = None if x is None else self.num(x, loc_field(loc, f))
        if not 0 < kw["yfov"] < np.pi:
            raise self.error(loc_field(loc, "yfov"), f"{kw['yfov']!r} is not a vertical field of view; expected radians between 0 and pi")
        if kw["aspect"] is not None and kw["aspect"] <= 0:
            raise self.error(loc_field(loc, "aspect"), f"{kw['aspect']!r}: the aspect ratio (width / height) must be positive")
        if kw["znear"] < 0 or (kw["type"] == "perspective" and kw["znear"] == 0):
            need = "positive" if kw["type"] == "perspective" else "zero or positive"
            raise self.error(loc_field(loc, "znear"), f"{kw['znear']!r}: the near plane distance (metres) must be {need}")
        if kw["zfar"] is not None and kw["zfar"] <= kw["znear"]:
            raise self.error(loc_field(loc, "zfar"), f"{kw['zfar']!r} is not beyond znear {kw['znear']!r}")
        for f in ("xmag", "ymag"):
            if kw[f] == 0:
                raise self.error(loc_field(loc, f), "must not be zero")
        return Camera(**kw)

    def node(self, nd: dict, loc: str, names: list[str], cam_names: list[str]) -> Node:
        parent = nd.get("parent")
        p = None if parent is None else self.ref(parent, loc_field(loc, "parent"), names, "node")
        t = self.vec(nd.get("translation", [0.0, 0.0, 0.0]), loc_field(loc, "translation"), 3, "[x, y, z] in metres")
        r = self.vec(nd.get("rotation", [0.0, 0.0, 0.0, 1.0]), loc_field(loc, "rotation"), 4, "a quaternion [x, y, z, w]")
        self.quat(r, loc_field(loc, "rotation"))
        s = self.vec(nd.get("scale", [1.0, 1.0, 1.0]), loc_field(loc, "scale"), 3, "[x, y, z] scale factors")
        matrix = None
        if nd.get("matrix") is not None:
            mloc = loc_field(loc, "matrix")
            rows = self.array(nd["matrix"], mloc, "a 4x4 matrix as 4 rows of 4 numbers")
            if len(rows) != 4:
                raise self.error(
                    mloc,
                    f"expected 4 rows of 4 numbers, got {len(rows)} entries "
                    "(perftime writes matrices by rows, not glTF's flat column-major list)",
                )
            matrix = [self.vec(row, loc_index(mloc, i), 4, "a row of 4 numbers") for i, row in enumerate(rows)]
        cam = nd.get("camera")
        c = None if cam is None else self.ref(cam, loc_field(loc, "camera"), cam_names, "camera")
        return Node(name=nd["name"], parent=p, translation=t, rotation=r, scale=s, matrix=matrix, camera=c)

    def targets(self, x: Any, loc: str, names: list[str]) -> dict[str, Target]:
        self.obj(x, loc, "a map of target names to targets", tuple(x) if isinstance(x, dict) else ())
        out = {}
        for name, t in x.items():
            if name.startswith("_"):  # a comment
                continue
            tloc = f"{loc}[{json.dumps(name, ensure_ascii=False)}]"
            self.obj(t, tloc, "a target", TARGET_FIELDS, required=("node",))
            node = self.ref(t["node"], loc_field(tloc, "node"), names, "node")
            off = self.vec(t.get("offset", [0.0, 0.0, 0.0]), loc_field(tloc, "offset"), 3, "[x, y, z] in the node's frame, metres")
            out[name] = Target(node=node, offset=off)
        return out

    def animation(self, a: Any, loc: str, names: list[str], nodes: list[Node]) -> Animation:
        self.obj(a, loc, "an animation", ANIM_FIELDS, required=("name",))
        name = self.string(a["name"], loc_field(loc, "name"))
        chans_in = self.array(a.get("channels", []), loc_field(loc, "channels"), "a list of channels")
        channels = []
        seen: dict[tuple[int, str, int | None], int] = {}
        for i, c in enumerate(chans_in):
            cloc = loc_index(loc_field(loc, "channels"), i)
            ch = self.channel(c, cloc, names, nodes)
            key = (ch.node, ch.path, ch.component)
            if key in seen:
                raise self.error(cloc, f"{ch.label(Scene(nodes=nodes))} is already animated by channels[{seen[key]}]; merge the two")
            whole = (ch.node, ch.path, None)
            if ch.component is not None and whole in seen:
                raise self.error(
                    cloc,
                    f"{nodes[ch.node].name}.{ch.path} is animated as a whole by channels[{seen[whole]}] "
                    "and per component here; use one or the other",
                )
            if ch.component is None:
                parts = [j for (n, p, comp), j in seen.items() if n == ch.node and p == ch.path and comp is not None]
                if parts:
                    raise self.error(
                        cloc,
                        f"{nodes[ch.node].name}.{ch.path} is animated per component by channels[{parts[0]}] "
                        "and as a whole here; use one or the other",
                    )
            seen[key] = i
            channels.append(ch)
        return Animation(name=name, channels=channels)

    def channel(self, c: Any, loc: str, names: list[str], nodes: list[Node]) -> Channel:
        self.obj(c, loc, "a channel", CHANNEL_FIELDS, required=("node", "path", "keys"))
        node = self.ref(c["node"], loc_field(loc, "node"), names, "node")
        path = self.choice(c["path"], loc_field(loc, "path"), PATHS)
        if nodes[node].matrix is not None and path != "weights":
            raise self.error(
                loc_field(loc, "node"),
                f"node {nodes[node].name!r} has a matrix, so its {path} cannot be animated (glTF's rule); "
                "give it translation/rotation/scale instead",
            )
        comp = c.get("component")
        if comp is not None:
            comp = self.integer(comp, loc_field(loc, "component"), "a component index (a whole number) or null")
            hi = DIM.get(path)
            if comp < 0 or (hi is not None and comp >= hi):
                rng = f"0 to {hi - 1}" if hi is not None else "0 or more"
                raise self.error(loc_field(loc, "component"), f"{comp} is not a component of {path}; expected {rng}")
        dflt_kind = "quaternion" if (path == "rotation" and comp is None) else "vector"
        kind = self.choice(c.get("kind", dflt_kind), loc_field(loc, "kind"), ("vector", "quaternion"))
        if kind == "quaternion" and (path != "rotation" or comp is not None):
            what = f"{path}[{comp}]" if comp is not None else path
            raise self.error(loc_field(loc, "kind"), f"'quaternion' is only for whole rotation channels, not {what}")
        dflt_interp = self.choice(c.get("interp", "linear"), loc_field(loc, "interp"), tuple(INTERP_CODES))
        meta = {}
        if "meta" in c:
            meta = _plain(self.obj(c["meta"], loc_field(loc, "meta"), "free-form data", tuple(c["meta"]) if isinstance(c["meta"], dict) else ()))
        curve_meta = {}
        if "curve_meta" in c:
            cm = c["curve_meta"]
            curve_meta = _plain(self.obj(cm, loc_field(loc, "curve_meta"), "free-form data", tuple(cm) if isinstance(cm, dict) else ()))
        dim = 1 if comp is not None else DIM.get(path)
        curve = self.curve(c["keys"], loc_field(loc, "keys"), dim, kind, dflt_interp, path, curve_meta, comp is not None)
        return Channel(node=node, path=path, curve=curve, component=comp, meta=meta)

    def curve(
        self, keys_in: Any, loc: str, dim: int | None, kind: str, dflt_interp: str, path: str, meta: dict,
        one_component: bool,
    ) -> Curve:
        keys = self.array(keys_in, loc, "a list of keys")
        if not keys:
            raise self.error(loc, "a channel needs at least one key")
        n = len(keys)
        times = np.empty(n)
        rows: list[list[float]] = []
        interp = np.empty(n, dtype=np.uint8)
        mode = np.empty(n, dtype=np.uint8)
        joined = np.empty(n, dtype=bool)
        given_in: list[list[float] | None] = []
        given_out: list[list[float] | None] = []
        for i, k in enumerate(keys):
            kloc = loc_index(loc, i)
            self.obj(k, kloc, "a key", KEY_FIELDS, required=("t", "v"))
            t = self.num(k["t"], loc_field(kloc, "t"), "a time in seconds")
            if i and not t > times[i - 1]:
                raise self.error(loc_field(kloc, "t"), f"{t!r} is not after the previous key's {float(times[i - 1])!r}; key times must increase")
            times[i] = t
            v = k["v"]
            vloc = loc_field(kloc, "v")
            is_num = isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
            if dim is None:  # weights: as many components as the first key has
                dim = 1 if is_num else len(self.array(v, vloc, "a list of weights"))
                if dim == 0:
                    raise self.error(vloc, "expected at least one weight")
            if one_component:
                row = [self.num(v, vloc, "a number (this channel animates one component)")]
            elif dim == 1 and is_num:
                row = [self.num(v, vloc)]
            else:
                what = f"{dim} weights" if path == "weights" else {3: "[x, y, z]", 4: "[x, y, z, w]"}[dim]
                row = self.vec(v, vloc, dim, what)
            if path == "rotation" and not one_component:
                self.quat(row, vloc)
            rows.append(row)
            interp[i] = INTERP_CODES[self.choice(k.get("interp", dflt_interp), loc_field(kloc, "interp"), tuple(INTERP_CODES))]
            hin = None if k.get("in") is None else self.handle(k["in"], loc_field(kloc, "in"), dim, -1)
            hout = None if k.get("out") is None else self.handle(k["out"], loc_field(kloc, "out"), dim, +1)
            given_in.append(hin)
            given_out.append(hout)
            dflt_mode = "fixed" if (hin is not None or hout is not None) else "auto"
            mode[i] = MODE_CODES[self.choice(k.get("mode", dflt_mode), loc_field(kloc, "mode"), tuple(MODE_CODES))]
            joined[i] = self.choice(k.get("handles", "joined"), loc_field(kloc, "handles"), ("joined", "broken")) == "joined"
        assert dim is not None
        values = np.array(rows, dtype=np.float64).reshape(n, dim)
        in_dt, in_dv, out_dt, out_dv = default_handles(times, values, mode)
        for i in range(n):
            if given_in[i] is not None:
                in_dt[i] = given_in[i][0]
                in_dv[i] = given_in[i][1:]
            if given_out[i] is not None:
                out_dt[i] = given_out[i][0]
                out_dv[i] = given_out[i][1:]
        for i in range(n - 1):
            if interp[i] != Interp.BEZIER:
                continue
            h = float(times[i + 1] - times[i])
            span = float(out_dt[i] - in_dt[i + 1])
            if span > h * (1 + 1e-9):
                raise self.error(
                    loc_index(loc, i),
                    f"its out handle ({float(out_dt[i])!r} s) and keys[{i + 1}]'s in handle ({-float(in_dt[i + 1])!r} s back) "
                    f"overlap in time: together {span!r} s on a segment {h!r} s long, so the curve would go back in time; shorten them",
                )
        try:
            return Curve(
                times=times, values=values, interp=interp, in_dt=in_dt, in_dv=in_dv, out_dt=out_dt,
                out_dv=out_dv, mode=mode, joined=joined, kind=kind, meta=meta,
            )
        except CurveError as e:  # e.g. auto handles that overflow on keys microseconds apart
            raise self.error(loc, str(e)) from e

    def handle(self, x: Any, loc: str, dim: int, side: int) -> list[float]:
        what = f"[dt, dv] (seconds, value offset)" if dim == 1 else f"[dt, {dim} value offsets] ({dim + 1} numbers)"
        h = self.vec(x, loc, dim + 1, what)
        if side < 0 and h[0] > 0:
            raise self.error(loc_index(loc, 0), f"{h[0]!r}: an in handle points back in time; its dt must be <= 0 seconds")
        if side > 0 and h[0] < 0:
            raise self.error(loc_index(loc, 0), f"{h[0]!r}: an out handle points forward in time; its dt must be >= 0 seconds")
        return h


def scene_from_dict(d: dict, *, source: str) -> Scene:
    """Build a scene from the native JSON form, validating everything.

    Parameters
    ----------
    d : dict
        Parsed JSON (as :func:`json.load` gives it) or :func:`scene_to_dict` output.
    source : str
        Name used at the start of error messages (usually the file name).

    Returns
    -------
    Scene
        ``meta`` holds ``"source"``, and ``"targets"`` / ``"extras"`` when given.

    Raises
    ------
    SceneError
        Naming ``source``, the JSON location and what was expected.
    """
    return _Reader(source).scene(d)


def load_native(path: str | os.PathLike | dict) -> Scene:
    """Read a native ``.perftime.json`` scene.

    Parameters
    ----------
    path : str or path-like, or dict
        The file (UTF-8 JSON), or an already parsed dict (then messages
        name the source ``<dict>``).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Unreadable file, text that is not JSON (with line and column), a
        file from a newer format version, or any invalid field.
    """
    if isinstance(path, dict):
        return scene_from_dict(path, source="<dict>")
    src = os.fspath(path)
    try:
        with open(src, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise SceneError(f"{src}: cannot read the scene file: {e.strerror or e}") from e
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise SceneError(f"{src}: not UTF-8 text (byte {e.start}); a perftime scene is a UTF-8 JSON file") from e
    try:
        d = json.loads(text, object_pairs_hook=_object_hook)
    except json.JSONDecodeError as e:
        raise SceneError(f"{src}: line {e.lineno}, column {e.colno}: not valid JSON: {e.msg}") from e
    except RecursionError as e:
        raise SceneError(f"{src}: JSON nested too deeply") from e
    return scene_from_dict(d, source=src)
