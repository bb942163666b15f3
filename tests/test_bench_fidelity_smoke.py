"""bench_fidelity's quick path still runs end to end on one tiny case (its figures are not checked)."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def test_bench_fidelity_runs_on_one_scene_and_prints_its_tables(capsys):
    from benchmarks import bench_fidelity

    assert bench_fidelity.main(["--quick", "--scene", "turn-cubicspline", "--method", "minmax"]) == 0
    out = capsys.readouterr().out
    for label in ("[careful]", "[sloppy]", "[careful-jitterfree]", "must show", "minmax", "dtw",
                  "zero-tangent turns", "PASS" if "PASS" in out else "FAIL"):
        assert label in out, label


def test_the_dtw_baseline_recovers_an_exact_trace():
    from benchmarks.bench_fidelity import dtw_key_times
    from benchmarks.fidelity_scenes import make_take, turnaround_scenes

    case = make_take(turnaround_scenes()[0], "careful-jitterfree", 0)
    err = dtw_key_times(case) - case.truth
    assert np.abs(err[1:-1]).max() < 0.05  # seconds: a baseline, not a straw man
