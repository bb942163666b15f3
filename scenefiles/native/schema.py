"""The native scene format's names, fields and defaults, shared by its reader and writer."""

from __future__ import annotations

import re

import numpy as np

from retime.curves import Curve, Interp, TangentMode

FORMAT = "perftime-scene"
"""Value of the top-level ``"format"`` field."""

VERSION = 1
"""The format version this module writes, and the newest it reads."""

SUFFIX = ".perftime.json"
"""Conventional file name ending."""

INTERP_NAMES = {Interp.STEP: "step", Interp.LINEAR: "linear", Interp.BEZIER: "bezier"}
INTERP_CODES = {v: k for k, v in INTERP_NAMES.items()}
MODE_NAMES = {TangentMode.AUTO: "auto", TangentMode.FIXED: "fixed"}
MODE_CODES = {v: k for k, v in MODE_NAMES.items()}
DIM = {"translation": 3, "rotation": 4, "scale": 3}
CAMERA_TYPES = ("perspective", "orthographic")
INDEX_REF = re.compile(r"#(\d+)\Z")
QUAT_TOL = 1e-3  # allowed deviation of a quaternion's length from 1

TOP_FIELDS = ("format", "version", "nodes", "cameras", "animations", "targets", "extras")
NODE_FIELDS = ("name", "parent", "translation", "rotation", "scale", "matrix", "camera")
CAMERA_FIELDS = ("name", "type", "yfov", "aspect", "znear", "zfar", "xmag", "ymag")
ANIM_FIELDS = ("name", "channels")
CHANNEL_FIELDS = ("node", "path", "component", "kind", "interp", "keys", "meta", "curve_meta")
KEY_FIELDS = ("t", "v", "interp", "mode", "in", "out", "handles")
TARGET_FIELDS = ("node", "offset")


def loc_field(loc: str, field: str) -> str:
    return field if not loc else f"{loc}.{field}"


def loc_index(loc: str, i: int) -> str:
    return f"{loc}[{i}]"



def default_handles(times: np.ndarray, values: np.ndarray, mode: np.ndarray) -> tuple[np.ndarray, ...]:
    """The handles a key gets when the file omits them.

    ``AUTO`` keys get :meth:`Curve.update_auto_handles`'s Catmull-Rom
    handles; ``FIXED`` keys get flat handles a third of their segment long
    (:meth:`Curve.set_flat_handles`), as :meth:`Curve.from_keys` does.

    Parameters
    ----------
    times : ndarray, shape (n,)
        Key times, seconds, strictly increasing.
    values : ndarray, shape (n, d)
    mode : ndarray of uint8, shape (n,)
        :class:`TangentMode` per key.

    Returns
    -------
    in_dt : ndarray, shape (n,)
        Seconds, <= 0.
    in_dv : ndarray, shape (n, d)
    out_dt : ndarray, shape (n,)
        Seconds, >= 0.
    out_dv : ndarray, shape (n, d)
    """
    n, d = values.shape
    c = Curve(
        times=times, values=values, interp=Interp.LINEAR, in_dt=0.0, in_dv=np.zeros((n, d)),
        out_dt=0.0, out_dv=np.zeros((n, d)), mode=mode, joined=True,
    )
    c.set_flat_handles(c.mode != TangentMode.AUTO)
    c.update_auto_handles()
    return c.in_dt.copy(), c.in_dv.copy(), c.out_dt.copy(), c.out_dv.copy()

