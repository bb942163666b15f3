"""atomicio: the one atomic file writer of perftime.

Every output of the project -- scene files, recordings, CSVs, reports,
plots, screenshots -- is written by :func:`write_atomic` (one file) or
:func:`write_atomic_all` (several files that succeed or fail together).
The guarantees:

- the data goes to a temporary file in the target's own folder (so the
  final rename never crosses a file system), is flushed and fsync'ed;
- it is then renamed into place (``os.replace``), so a reader sees either
  the old file or the complete new one, never a partial file; the folder
  is fsync'ed where the platform allows, so the rename survives a power cut;
- on any error the temporary file is removed and nothing is left behind;
- a replaced file keeps its permission bits; a new one gets the usual
  ``0o666 & ~umask``;
- with ``overwrite=False`` an existing target is never replaced, not even
  one that appears while the data is being written (the temporary file is
  hard-linked into place, which fails if the name is taken).

Which files a command may write (never an input unless asked, ``--force``)
is the caller's policy (e.g. :class:`perftime.outputs.Outputs`); this module
only writes.  It imports nothing but the standard library, so every layer
(:mod:`scenefiles`, :mod:`replay`, :mod:`perftime`) may use it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Sequence

__all__ = ["AtomicWriteError", "write_atomic", "write_atomic_all"]


class AtomicWriteError(OSError):
    """A file of :func:`write_atomic_all` could not be written (nothing was written).

    Attributes
    ----------
    path : Path
        The target that failed.
    strerror : str
        The operating system's reason.
    """

    def __init__(self, path: Path, cause: OSError) -> None:
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.path = Path(path)
        self.cause = cause


def _mode_for(path: Path) -> int:
    """Permission bits for ``path``: its own if it exists, else ``0o666`` less the umask."""
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        um = os.umask(0)
        os.umask(um)
        return 0o666 & ~um


def _stage(path: Path, data: bytes) -> Path:
    """Write ``data`` to a new temporary file beside ``path``, flushed to disk; returns its path.

    Raises OSError (the temporary file removed) when the folder refuses it.
    """
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _mode_for(path))
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def _place(tmp: Path, path: Path, overwrite: bool) -> None:
    """Move the staged ``tmp`` to ``path``; without ``overwrite`` an existing ``path`` raises FileExistsError."""
    if overwrite:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)  # fails atomically if the name is taken, even if it appeared meanwhile
    except FileExistsError:
        raise
    except OSError:  # no hard links on this file system: check, then rename
        if os.path.lexists(path):
            raise FileExistsError(17, "File exists", str(path)) from None
        os.replace(tmp, path)
    else:
        tmp.unlink(missing_ok=True)


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable where the platform allows it (not on Windows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(path: str | os.PathLike, data: bytes | str, *, overwrite: bool = True) -> Path:
    """Write one file atomically.

    Parameters
    ----------
    path : str or path-like
        The target; its folder must exist.
    data : bytes or str
        The whole content; a str is written as UTF-8.
    overwrite : bool
        Replace an existing file.  With ``False`` an existing file raises
        :class:`FileExistsError` and is left untouched.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OSError
        The folder is missing or refuses the write (the target is unchanged,
        no temporary file remains); :class:`FileExistsError` as above.
    """
    p = Path(os.fspath(path))
    raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    if not overwrite and os.path.lexists(p):
        raise FileExistsError(17, "File exists", str(p))
    tmp = _stage(p, raw)
    try:
        _place(tmp, p, overwrite)
    finally:
        tmp.unlink(missing_ok=True)
    _fsync_dir(p.parent)
    return p


def write_atomic_all(files: Sequence[tuple[str | os.PathLike, bytes]]) -> list[Path]:
    """Write several files together: every one staged first, then all renamed into place.

    A failure while staging (a full disk, a refused folder) removes every
    temporary file and writes nothing, so a command's outputs appear all
    together or not at all.  Existing targets are replaced.

    Parameters
    ----------
    files : sequence of (path, bytes)
        In the order they are renamed (e.g. a glTF's ``.bin`` before the ``.gltf``).

    Returns
    -------
    list of Path

    Raises
    ------
    AtomicWriteError
        Naming the file that could not be written; nothing was written.
    """
    staged: list[tuple[Path, Path]] = []
    try:
        for path, data in files:
            p = Path(os.fspath(path))
            try:
                staged.append((_stage(p, bytes(data)), p))
            except OSError as exc:
                raise AtomicWriteError(p, exc) from exc
        for tmp, p in staged:
            os.replace(tmp, p)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    for folder in dict.fromkeys(p.parent for _, p in staged):
        _fsync_dir(folder)
    return [p for _, p in staged]
