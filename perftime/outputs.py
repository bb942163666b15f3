"""Every file a command writes, checked together before any work and written together at the end.

One rule for every command that writes files:

- each output's folder must exist and the output must not be a folder;
- two outputs of one command never name the same file (``-o x.gltf --report
  x.gltf``), nor the ``.bin`` written beside a ``.gltf``;
- an input is never overwritten, and an existing file is replaced only with
  ``--force`` (an input only by ``-o`` with ``--force``);
- nothing is written until every output has been produced in memory; then
  all are written to temporary files beside their targets and renamed into
  place (:func:`atomicio.write_atomic_all`), so a failure leaves no partial
  result behind.

A problem is a :class:`perftime.cli.UserError`: one line naming the option
and the file, exit status 2.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from atomicio import AtomicWriteError, write_atomic_all
from perftime.cli import UserError
from retime.errors import SceneError
from scenefiles.registry import SceneFormat, format_for_output


def _same(a: Path, b: Path) -> bool:
    """True if ``a`` and ``b`` name the same file (existing or not)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def scene_format(option: str, path: str | os.PathLike) -> SceneFormat:
    """The registry's format for a scene output, or a UserError listing the formats it knows.

    Parameters
    ----------
    option : str
        How the user named the output (``"-o"``, ``"--output"``), for the message.
    path : str or path-like
    """
    try:
        return format_for_output(path, option)
    except SceneError as exc:
        raise UserError(str(exc)) from None


@dataclass
class _Claim:
    option: str
    path: Path
    sidecar: bool = False


@dataclass
class Outputs:
    """The outputs of one command run.

    Parameters
    ----------
    inputs : iterable of Path
        Files the command reads; never written (except by an option claimed
        with ``may_replace_input=True`` under ``force``).
    force : bool
        The command's ``--force``: existing outputs may be replaced.
    """

    inputs: list[Path] = field(default_factory=list)
    force: bool = False
    claims: list[_Claim] = field(default_factory=list)

    def add_inputs(self, paths: Iterable[Path]) -> None:
        """Register more input files (e.g. a glTF's external buffers once it is read)."""
        self.inputs.extend(Path(p) for p in paths)
        for c in self.claims:
            self._check_input(c.option, c.path, may_replace_input=c.option == "-o")

    def _check_input(self, option: str, path: Path, *, may_replace_input: bool) -> None:
        for inp in self.inputs:
            if _same(path, inp):
                if may_replace_input and self.force:
                    return
                hint = " (pass --force to allow)" if may_replace_input else ""
                raise UserError(f"{option} {path}: that is an input file; refusing to overwrite it{hint}")

    def claim(self, option: str, path: str | os.PathLike, *, may_replace_input: bool = False,
              check_exists: bool = True, sidecar: bool = False) -> Path:
        """Check one output before any work is done, and remember it.

        Parameters
        ----------
        option : str
            How the user named it (``"-o"``, ``"--report"``, ``"OUT"``), for messages.
        path : str or path-like
        may_replace_input : bool
            ``--force`` lets this output replace an input file.
        check_exists : bool
            Refuse an existing file without ``--force``.  ``False`` for a
            file that may or may not be written (the ``.bin`` beside a
            ``.gltf``): it is checked again when it is really written.
        sidecar : bool
            A file written beside another output rather than named by the user.

        Returns
        -------
        Path

        Raises
        ------
        UserError
            Folder missing, a folder given as a file, a collision with
            another output or an input, or an existing file without ``--force``.
        """
        p = Path(path)
        what = f"{option} {p}"
        if p.is_dir():
            raise UserError(f"{what}: is a folder; expected a file name")
        parent = p.parent
        if not parent.is_dir():
            if parent.exists():
                raise UserError(f"{what}: {parent} is not a folder")
            raise UserError(f"{what}: the folder {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise UserError(f"{what}: cannot write in the folder {parent}")
        for c in self.claims:
            if _same(p, c.path):
                if c.sidecar:
                    raise UserError(f"{what}: collides with {c.path.name}, which is written beside the {c.option} "
                                    "output; choose another name")
                if sidecar:
                    raise UserError(f"{c.option} {c.path}: collides with {p.name}, which is written beside the "
                                    f"{option} output; choose another name")
                raise UserError(f"{what}: the same file as {c.option} {c.path}; every output needs its own name")
        self._check_input(option, p, may_replace_input=may_replace_input)
        if check_exists and p.exists() and not self.force:
            raise UserError(f"{what}: already exists; refusing to replace it (choose another name or pass --force)")
        self.claims.append(_Claim(option, p, sidecar))
        return p

    def claim_scene(self, option: str, path: str | os.PathLike, *, may_replace_input: bool = True) -> SceneFormat:
        """Claim a scene output and the files its format may write beside it (a ``.gltf``'s ``.bin``).

        Returns
        -------
        SceneFormat
            The registry's format for ``path``.

        Raises
        ------
        UserError
            An unknown suffix (the message lists the known ones), or as :meth:`claim`.
        """
        fmt = scene_format(option, path)
        p = self.claim(option, path, may_replace_input=may_replace_input)
        for side in fmt.sidecars(p):
            self.claim(option, side, check_exists=False, sidecar=True)
        return fmt

    def write_all(self, files: list[tuple[str, Path, bytes]]) -> None:
        """Write every output at once: temporary files first, then renames.

        Parameters
        ----------
        files : list of (option, path, bytes)
            A path not claimed before (a ``.bin`` whose name was only known
            after the work) is claimed now.

        Raises
        ------
        UserError
            A late claim fails, or the file system refuses a write (nothing is left behind).
        """
        for option, path, _ in files:
            known = any(_same(path, c.path) and not c.sidecar for c in self.claims)
            if not known:
                side = [c for c in self.claims if c.sidecar and _same(path, c.path)]
                if side:
                    self.claims.remove(side[0])
                self.claim(option, path, may_replace_input=option == "-o")
        try:
            write_atomic_all([(path, data) for _, path, data in files])
        except AtomicWriteError as exc:
            opt = next((o for o, path, _ in files if _same(path, exc.path)), files[0][0])
            raise UserError(f"{opt} {exc.path}: cannot write it ({exc.strerror or exc}); nothing was written") from None
