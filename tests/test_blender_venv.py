"""Run the Blender tests in a Python of their own, with ``bpy`` 5.0.1, as part of the normal test command.

``bpy`` 5.0.1 (Blender as a module) requires Python 3.11 and ``numpy<2``, so it cannot
join the main test environment without pulling numpy down to 1.26 (and OpenCV down to
4.11) for the whole suite.  This test builds a separate virtual environment the way
Blender itself is set up for the extension -- ``bpy`` with its numpy 1.26, scipy (the
extension bundles it), no numba -- once, in ``.cache/bpy-5.0.1/`` of the checkout
(reused while its stamp matches :data:`REQUIREMENTS`), and runs
``tests/test_blender_bpy.py`` and ``tests/test_blender_model.py`` in it against this
source tree.  See docs/blender.md ("Tests") for the measured cost.

``PERFTIME_BPY`` chooses what happens:

``auto`` (default)
    build the environment if it is missing; if that is impossible (no Python 3.11,
    no network, no ``bpy`` wheel for this platform) skip with the reason.
``0``
    skip (a quick run that leaves the Blender tests out).
``require``
    as ``auto``, but fail where ``auto`` would skip.

``PERFTIME_BPY_VENV`` puts the environment elsewhere.  In a Python where ``bpy``
imports, ``tests/test_blender_bpy.py`` runs directly and this test skips.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: what the Blender tests' environment holds (numpy comes with bpy's own pin, numpy>=1.26,<2)
REQUIREMENTS = ("bpy==5.0.1", "scipy>=1.11,<2", "pytest>=7.4", "hypothesis>=6.90")
TESTS = ("tests/test_blender_bpy.py", "tests/test_blender_model.py")
STAMP = "perftime-bpy-ready.json"
#: seconds allowed for building the environment (a 374 MB wheel) and for the tests in it
INSTALL_TIMEOUT = 1800
RUN_TIMEOUT = 1800


def _mode() -> str:
    mode = os.environ.get("PERFTIME_BPY", "auto").strip().lower() or "auto"
    if mode not in ("auto", "0", "require"):
        pytest.fail(f"PERFTIME_BPY={mode!r}: expected auto, 0 or require", pytrace=False)
    return mode


def _venv_dir() -> Path:
    return Path(os.environ.get("PERFTIME_BPY_VENV") or ROOT / ".cache" / "bpy-5.0.1")


def _venv_python(venv: Path) -> Path:
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _python311() -> str | None:
    """A Python 3.11 to build the environment with (bpy 5.0 is built for 3.11 only), or None."""
    if sys.version_info[:2] == (3, 11):
        return sys.executable
    return shutil.which("python3.11")


class _Lock:
    """An exclusive lock on ``path`` (two test runs must not build one environment at once)."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.f = open(self.path, "a+")
        try:
            import fcntl

            fcntl.flock(self.f, fcntl.LOCK_EX)
        except ImportError:  # Windows: no flock; concurrent builds are the user's to avoid
            pass
        return self

    def __exit__(self, *exc):
        self.f.close()


def _ready(venv: Path) -> bool:
    try:
        stamp = json.loads((venv / STAMP).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return stamp.get("requirements") == list(REQUIREMENTS) and _venv_python(venv).exists()


def _build(venv: Path) -> str | None:
    """Make the environment; None when done, else why it could not be made (one line)."""
    py = _python311()
    if py is None:
        return f"bpy 5.0 needs Python 3.11; this is {sys.version.split()[0]} and no python3.11 is on PATH"
    if venv.exists():
        shutil.rmtree(venv)
    t0 = time.perf_counter()
    steps = (("python -m venv", [py, "-m", "venv", str(venv)]),
             (f"pip install {' '.join(REQUIREMENTS)}",
              [str(_venv_python(venv)), "-m", "pip", "install", "--disable-pip-version-check", "-q", *REQUIREMENTS]))
    for label, cmd in steps:
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=INSTALL_TIMEOUT)
        except subprocess.TimeoutExpired:
            why = f"{label}: no result within {INSTALL_TIMEOUT} s"
        else:
            if r.returncode == 0:
                continue
            lines = [ln for ln in (r.stderr or r.stdout).splitlines()
                     if ln.strip() and not ln.startswith("WARNING: Location")]
            why = f"{label} failed: {lines[-1] if lines else f'exit {r.returncode}'}"
        shutil.rmtree(venv, ignore_errors=True)  # half made: the next run starts again
        return why
    (venv / STAMP).write_text(json.dumps({"requirements": list(REQUIREMENTS),
                                          "seconds": round(time.perf_counter() - t0, 1)}), encoding="utf-8")
    return None


@pytest.mark.slow
def test_blender_tests_pass_in_a_bpy_environment():
    """tests/test_blender_bpy.py (real Blender, headless) and the pure tests on Blender's numpy, without numba."""
    mode = _mode()
    try:
        import bpy  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("bpy imports in this Python: tests/test_blender_bpy.py runs here directly")
    if mode == "0":
        pytest.skip("PERFTIME_BPY=0: the Blender tests left out")
    venv = _venv_dir()
    with _Lock(venv.with_name(venv.name + ".lock")):
        why = None if _ready(venv) else _build(venv)
    if why is not None:
        msg = f"no bpy environment at {venv}: {why} (see docs/blender.md, Tests)"
        if mode == "require":
            pytest.fail(msg, pytrace=False)
        pytest.skip(msg)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    env.pop("PYTHONHOME", None)
    cmd = [str(_venv_python(venv)), "-m", "pytest", "-q", "-p", "no:cacheprovider", *TESTS]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=RUN_TIMEOUT)
    out = (r.stdout + r.stderr).strip().splitlines()
    print("\n".join(out[-3:]))  # the summary, for -s / -rA
    assert r.returncode == 0, f"{' '.join(cmd)} (in {venv}) exited {r.returncode}:\n" + "\n".join(out[-80:])
    assert "passed" in out[-1], out[-1]
