"""numba, optional: the one place that knows whether it is installed, and compiles kernels with a cache.

The core runs without numba (numpy 1.26 or later is enough): every
compiled kernel has a numpy fallback beside it that gives the same result.
A module asks for its kernels with :func:`compiled`, which builds them
once per process when numba is installed and answers None otherwise; the
caller then takes its numpy path.  :func:`without_numba` makes every
:func:`compiled` answer None for a while (tests compare the two paths).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Callable, Iterator, TypeVar

T = TypeVar("T")

_AVAILABLE: bool | None = None
_BUILT: dict[tuple[Callable[..., Any], tuple], Any] = {}
_OFF = 0


def numba_available() -> bool:
    """Whether numba can be imported (asked once per process)."""
    global _AVAILABLE
    if _AVAILABLE is None:
        try:
            import numba  # noqa: F401
        except ImportError:  # pragma: no cover - numba is a dependency; this is the fallback
            _AVAILABLE = False
        else:
            _AVAILABLE = True
    return _AVAILABLE


def njit_cached(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``numba.njit`` with an on-disk cache where one can be written (else compiled per process).

    Only to be called when :func:`numba_available` (inside a ``build`` given to :func:`compiled`).
    """
    import numba

    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except (OSError, RuntimeError):  # pragma: no cover - a read-only install without a user cache directory
        return numba.njit(nogil=True)(fn)


_FMA: Any = None


def fused_multiply_add() -> Callable[[float, float, float], float]:
    """``fma(a, b, c)``: ``a * b + c`` rounded once, callable in a compiled kernel (LLVM's ``llvm.fma``).

    numba has no ``math.fma`` before Python 3.13.  BLAS kernels fuse their
    multiply-adds, so a kernel that must give a numpy product's very bits does
    the same.  Only to be called when :func:`numba_available` (when a kernel
    module is imported, inside a ``build`` given to :func:`compiled`).
    """
    global _FMA
    if _FMA is None:
        from numba.core import cgutils, types
        from numba.extending import intrinsic

        ir = cgutils.ir  # llvmlite, as numba imports it (what the core imports names numba, not its own backend)

        @intrinsic
        def fma(typingctx, a, b, c):  # pragma: no cover - compiled
            sig = types.float64(types.float64, types.float64, types.float64)

            def codegen(context, builder, signature, args):
                d = ir.DoubleType()
                fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
                return builder.call(fn, args)

            return sig, codegen

        _FMA = fma
    return _FMA


def compiled(build: Callable[..., T], *args: Any) -> T | None:
    """``build(*args)``, once per process, when numba is installed; None without numba.

    Parameters
    ----------
    build : callable
        Makes the kernel(s) with :func:`njit_cached`; called at most once per ``args``.
    *args
        Hashable variants (e.g. the points' dimension).

    Returns
    -------
    The kernel(s), or None: take the numpy path.
    """
    if _OFF or not numba_available():
        return None
    key = (build, args)
    if key not in _BUILT:
        _BUILT[key] = build(*args)
    return _BUILT[key]


def compile_pending(module: str = "retime.follow_kernels", function: str = "follow_loop") -> bool:
    """Whether numba will compile kernels on their first use here: no on-disk cache of ``module.function`` found.

    Looked for where numba's cache puts it: under ``NUMBA_CACHE_DIR`` when
    that is set, else in ``__pycache__`` beside the module; a cache numba
    keeps elsewhere (a read-only install) reads as pending, so a front end
    then says once too often that the first run compiles.  False without
    numba.
    """
    import importlib.util
    import os
    from pathlib import Path

    if not numba_available():
        return False
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        return False
    src = Path(spec.origin)
    pattern = f"{src.stem}.{function}-*.nbi"
    root = os.environ.get("NUMBA_CACHE_DIR")
    places = [p for p in Path(root).glob("*") if p.is_dir()] if root else [src.parent / "__pycache__"]
    return not any(any(p.glob(pattern)) for p in places if p.is_dir())


def first_compile_note(detail: str = "") -> str | None:
    """The note a front end prints before its first retiming when :func:`compile_pending`, else None.

    ``detail`` is added at the end of the brackets (what waits meanwhile).
    """
    if not compile_pending():
        return None
    return f"note: first run: compiling perftime's numeric kernels (once, kept on disk; about a minute{detail})"


@contextmanager
def without_numba() -> Iterator[None]:
    """Within the block :func:`compiled` answers None, so every kernel takes its numpy path."""
    global _OFF
    _OFF += 1
    try:
        yield
    finally:
        _OFF -= 1


__all__ = ["numba_available", "njit_cached", "fused_multiply_add", "compiled", "without_numba"]
