"""retime.jit.compile_pending: whether the first retiming will compile the kernels (the CLI then says so)."""

from __future__ import annotations

import pytest

from retime.jit import compile_pending, first_compile_note, numba_available

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed: nothing is compiled")


def test_an_empty_cache_directory_means_the_kernels_will_be_compiled(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compile_pending()
    assert first_compile_note(", the window waits").startswith("note: first run: compiling")
    # numba's index of the kernel, in the per-tree folder it makes under NUMBA_CACHE_DIR
    tree = tmp_path / "retime_0123abcd"
    tree.mkdir()
    (tree / "follow_kernels.follow_loop-600.py311.nbi").write_bytes(b"")
    assert not compile_pending()
    assert first_compile_note() is None
    # another kernel's index says nothing about this one
    assert compile_pending("retime.follow_kernels", "no_such_kernel")


def test_an_unknown_module_is_not_pending():
    assert not compile_pending("retime.no_such_module")
