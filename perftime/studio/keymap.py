"""Every key of the studio in one table: the key dispatch, the help overlay and docs/studio.md come from it.

A :class:`Binding` says which keys, with which modifiers, in which modes,
run which action of the :class:`~perftime.studio.app.Studio` (a public
method of that name, called with the binding's ``args``), and what the
help says about it.  :func:`lookup` picks the binding for one key press;
:data:`HELP` (the rows of the help overlay, in table order) and
:func:`markdown_table` (the table in docs/studio.md, checked by
``tests/test_studio_docs.py``) are made from the same table, so a new key
is one new row here.

Key names are pygame's (``pygame.key.name``): ``"p"``, ``"escape"``,
``"["``, ``"[-]"`` (keypad minus), ``"enter"`` (keypad Enter), ``"return"``;
``"*"`` stands for any key.
"""

from __future__ import annotations

from dataclasses import dataclass

from perftime.studio.modes import ALL, ARMED, EDIT, IDLE, MATCHING, ORBIT, RECORDING, TAP
from retime.correspondence import method_names

ANY_KEY = "*"


@dataclass(frozen=True)
class Binding:
    """One entry of the key table.

    Attributes
    ----------
    keys : tuple of str
        pygame key names this binding answers to (``"*"``: any key).
    action : str
        Name of the :class:`~perftime.studio.app.Studio` method it runs.
    modes : frozenset of str
        Modes it acts in (:mod:`perftime.studio.modes`).
    ctrl : bool or None
        Ctrl (or Cmd) must be held (True), must not be (False), or either (None).
    shift : bool or None
        Shift must be held (True) or either (None).
    args : tuple
        Passed to the action.
    label, help : str
        The help row this binding starts (keys as shown, what they do); empty
        for bindings described by another row.
    keeps_help : bool
        The key does not close the help overlay first (Esc and H handle it themselves).
    """

    keys: tuple[str, ...]
    action: str
    modes: frozenset[str] = IDLE
    ctrl: bool | None = False
    shift: bool | None = None
    args: tuple = ()
    label: str = ""
    help: str = ""
    keeps_help: bool = False

    def matches(self, key: str, ctrl: bool, shift: bool, mode: str) -> bool:
        """Whether this binding answers a press of ``key`` with these modifiers in ``mode``."""
        return ((key in self.keys or ANY_KEY in self.keys) and mode in self.modes
                and (self.ctrl is None or self.ctrl == ctrl) and (self.shift is None or self.shift == shift))

    def rank(self) -> tuple[int, int, int]:
        """Which of several matching bindings wins: a named key over any key, then the one
        bound to fewer modes, then one that asks for Shift (larger wins)."""
        return (ANY_KEY not in self.keys, -len(self.modes), self.shift is not None)


def _b(keys: str | tuple[str, ...], action: str, *args, **kw) -> Binding:
    return Binding((keys,) if isinstance(keys, str) else tuple(keys), action, args=tuple(args), **kw)


#: the studio's key table; help rows appear in this order
KEYMAP: tuple[Binding, ...] = (
    _b(("h", "f1"), "toggle_help", modes=ALL, keeps_help=True,
       label="H / F1", help="show or hide this help"),
    _b("escape", "escape", modes=ALL, ctrl=None, keeps_help=True,
       label="Esc", help="leave the current mode (cancels a take in progress, a pending edit, a selection)"),
    _b("p", "arm", label="P", help="perform: then draw with the mouse (press, trace, release) or the device's pen; "
                                   "devices without a pen: Space starts and stops"),
    _b("space", "start_take_by_key", modes=frozenset({ARMED})),
    _b("space", "end_take_by_key", modes=frozenset({RECORDING})),
    _b("[", "step_speed", -1, label="[  ]",
       help="playback speed while performing: 0.25, 0.5, 0.75, 1x (times are scaled back)"),
    _b("]", "step_speed", +1),
    _b("g", "toggle_ghost", label="G", help="play the animation beside the stroke while performing (on/off)"),
    _b("e", "toggle_edit", label="E",
       help="fix the match: click a number to select it, drag it along either path to move it, "
            "Del to delete it; click the path then the take (or the take then the path) to add one"),
    _b(("delete", "backspace"), "delete_selected", modes=frozenset({EDIT})),
    _b("k", "select_span", label="K",
       help="partial retake: click two keys (on the path or the timeline), then P performs only that span"),
    _b((",",), "step_overlap", -1, label=",  .", help="seam overlap of a partial retake: -/+ 0.1 s of animation time"),
    _b((".",), "step_overlap", +1),
    _b("a", "start_taps", label="A",
       help="tap timing: while the animation plays, press Space (or click, or tap the pen) once per key, in "
            "order; Backspace takes the last tap back, Enter applies (keys land on the taps), Esc cancels"),
    _b(("space",), "tap_key", modes=frozenset({TAP})),
    _b(("backspace", "delete"), "untap", modes=frozenset({TAP})),
    _b(("return", "enter"), "apply_taps", modes=frozenset({TAP})),
    _b("i", "toggle_ease", label="I",
       help="ease from the performer's speed when the next take is matched (on/off): handles' time offsets "
            "(glTF CUBICSPLINE: split exactly), the path unchanged"),
    _b("m", "next_method", label="M", help=f"next matching method ({', '.join(method_names())})"),
    _b("t", "next_target", label="T / click a grey path", help="next target / choose that node as the target"),
    _b("v", "next_view", label="V",
       help="next view: front, side, top, fit (the plane of the path), orbit, the scene's cameras"),
    _b("o", "start_orbit", label="O", help="orbit: arrow keys or drag turn the view; Enter or Esc leaves"),
    _b("left", "turn_orbit", -5, 0, modes=frozenset({ORBIT})),
    _b("right", "turn_orbit", 5, 0, modes=frozenset({ORBIT})),
    _b("up", "turn_orbit", 0, 5, modes=frozenset({ORBIT})),
    _b("down", "turn_orbit", 0, -5, modes=frozenset({ORBIT})),
    _b(("return", "enter", "o"), "leave_orbit", modes=frozenset({ORBIT})),
    _b("space", "toggle_play", label="Space", help="play or pause the preview (the retimed animation)"),
    _b("l", "toggle_loop", label="L / C", help="loop the preview / compare with the original (hollow dot)"),
    _b("c", "toggle_compare"),
    _b(("-", "[-]"), "scale_preview_speed", 0.5, label="-  =", help="preview speed 0.25 .. 2x"),
    _b(("=", "+", "[+]"), "scale_preview_speed", 2.0),
    _b("left", "scrub", -1, label="Left / Right, Home",
       help="scrub the preview one frame; back to the start; click or drag the timeline"),
    _b("right", "scrub", +1),
    _b("home", "rewind"),
    _b("z", "undo", ctrl=True, label="Ctrl+Z / Ctrl+Y", help="undo / redo (takes, edits, retakes, methods, views)"),
    _b("z", "redo", ctrl=True, shift=True),
    _b("y", "redo", ctrl=True),
    _b("s", "save", ctrl=True,
       label="Ctrl+S", help="save the retimed scene beside the input as NAME-retimed.EXT (never over the input)"),
    _b("e", "export", ctrl=True, label="Ctrl+E", help="export the take as a performance CSV (next to its recording)"),
    _b("q", "quit", label="Q / close", help="quit (asks again if the retiming is not saved)"),
    # what any other key does, by mode
    _b(ANY_KEY, "busy_matching", modes=frozenset({MATCHING}), ctrl=None),
    _b(ANY_KEY, "busy_take", modes=frozenset({ARMED, RECORDING, TAP}), ctrl=True),
    _b(ANY_KEY, "nothing", modes=ALL, ctrl=None),
)

#: (keys, what they do): the help overlay's rows (H or F1) and docs/studio.md's table
HELP: list[tuple[str, str]] = [(b.label, b.help) for b in KEYMAP if b.label]


def lookup(key: str, ctrl: bool, shift: bool, mode: str, table: tuple[Binding, ...] = KEYMAP) -> Binding | None:
    """The binding a press of ``key`` runs in ``mode`` (see :meth:`Binding.rank`), or None.

    Parameters
    ----------
    key : str
        pygame key name, lower case.
    ctrl, shift : bool
        Modifiers held (Cmd counts as Ctrl).
    mode : str
        The studio's mode.
    """
    best: Binding | None = None
    for b in table:
        if b.matches(key, ctrl, shift, mode) and (best is None or b.rank() > best.rank()):
            best = b
    return best


def keys_of(action: str, table: tuple[Binding, ...] = KEYMAP) -> set[str]:
    """Every key name bound to ``action``."""
    return {k for b in table if b.action == action for k in b.keys}


def markdown_table(rows: list[tuple[str, str]] | None = None) -> str:
    """The help rows as the Markdown table of docs/studio.md (header included, newline-terminated)."""
    rows = HELP if rows is None else rows
    out = ["| keys | what they do |", "|---|---|"]
    out += [f"| `{keys}` | {what} |" for keys, what in rows]
    return "\n".join(out) + "\n"


if __name__ == "__main__":  # python -m perftime.studio.keymap: the table for docs/studio.md
    print(markdown_table(), end="")
