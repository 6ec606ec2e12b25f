"""Reconstruction and recognition from 2D equal the CLI's (poses within float tolerance:
the CLI writes CSV text)."""
import json
import os

import numpy as np
import pytest

import quadmotion as qm
from conftest import run_cli, shared_data

AZ, EL = "0:30:330", "0:30:60"  # a coarse index grid keeps the test short


def _csv_poses(path, markers):
    import csv
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = np.full((len(rows), len(markers), 3), np.nan)
    for i, r in enumerate(rows):
        for j, m in enumerate(markers):
            for a, ax in enumerate("xyz"):
                v = r[f"{m}_{ax}"]
                out[i, j, a] = float(v) if v not in ("", "nan", "NaN") else np.nan
    return out


def test_reconstruct_from_trial_equals_cli(vhdc_m1_db, tmp_path):
    out = tmp_path / "rec.csv"
    cli = run_cli("reconstruct", vhdc_m1_db, "--from-trial", "Horse1_M1_walk2_kinematics", "--az", 70, "--el", 10,
                  "--views-az", AZ, "--views-el", EL, "-o", out, "--json")
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    assert mv.size == cli["index"]["entries"]
    inp = qm.input_from_trial(mv, db, "Horse1_M1_walk2_kinematics", 70, 10)
    r = qm.reconstruct(mv, inp)
    ref = _csv_poses(out, r.markers)
    assert r.poses.shape == ref.shape
    np.testing.assert_allclose(r.poses, ref, atol=0.01, equal_nan=True)  # CSV prints 0.001 mm
    s = r.summary()
    for key in ("frames", "valid_frames", "markers", "warnings"):
        assert s[key] == cli[key], key
    for key in ("mean_view", "mean_scale", "offset_mm"):
        assert s[key] == pytest.approx(cli[key], rel=1e-9, abs=1e-9), key
    for method, per in cli["errors_cm"].items():
        for subset, cm in per.items():
            assert s["errors_cm"][method][subset] == pytest.approx(cm, rel=1e-9), (method, subset)
    # The query never finds itself, and the answer is a horse: within 15 cm of the truth.
    assert r.errors["full"]["head+hooves"] < 15


def test_reconstruct_dlc_file_equals_cli(vhdc_m1_db, tmp_path):
    path = os.path.join(shared_data(), "horse-dlc", "CollectedData_lyphardcross.csv")
    if not os.path.exists(path):
        pytest.skip(f"shared data not found: {path}")
    out = tmp_path / "dlc.csv"
    run_cli("reconstruct", vhdc_m1_db, "--input2d", path, "--views-az", AZ, "--views-el", EL, "-o", out,
            "--fps", 30, "--json")
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    inp = qm.input_from_file(path)
    assert inp.known_scale == 0.0 and inp.units == "normalised"
    r = qm.reconstruct(mv, inp)
    ref = _csv_poses(out, r.markers)
    np.testing.assert_allclose(r.poses, ref, atol=0.01, equal_nan=True)


def test_reconstruct_from_array_matches_the_trial_input(vhdc_m1_db):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    inp = qm.input_from_trial(mv, db, "Horse1_M1_trot1_kinematics", 100, 20)
    arr = qm.Input2D(np.array(inp.points), inp.fps, trunk=np.array(inp.trunk))
    a = qm.reconstruct(mv, inp)
    b = qm.reconstruct(mv, arr, excluded=inp.excluded)
    np.testing.assert_array_equal(a.poses, b.poses)


def test_recognize_2d_equals_cli(vhdc_m1_db):
    cli = run_cli("recognize", vhdc_m1_db, "--from-trial", "Horse1_M1_trot2_kinematics", "--az", 90, "--el", 0,
                  "--views-az", AZ, "--views-el", EL, "--json")
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    inp = qm.input_from_trial(mv, db, "Horse1_M1_trot2_kinematics", 90, 0)
    res = qm.recognize_2d(mv, inp)
    assert res.labels("lng") == [f["label"] for f in cli["frames"]]


def test_multiview_knn_and_entries(vhdc_m1_db):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    assert mv.size == mv.frames * len(mv.grid)
    pts = mv.points.values[:50].reshape(-1, 5, 3)
    q = qm.project_f2d10(pts, qm.View(90, 0))
    rows, dist = mv.knn_batch(q, 8)
    for i in range(len(q)):
        # Each frame finds itself at its own view (distance 0) among its nearest entries.
        e = rows[i][0]
        assert dist[i][0] <= 1e-3
        np.testing.assert_allclose(mv.entry(int(e)), q[i], atol=1e-3)


class _LocalSource(qm.NeighbourSource):
    """The one-process index behind the NeighbourSource interface, counting its calls."""

    def __init__(self, mv):
        super().__init__()
        self.mv, self.calls = mv, 0

    def knn_batch(self, queries, k, excluded):
        self.calls += 1
        return self.mv.knn_batch(queries, k, excluded)


def test_reconstruct_from_a_python_source_equals_reconstruct(vhdc_m1_db):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    prior = qm.MultiViewPrior.build(db, AZ, EL)
    assert prior.size == mv.size and prior.markers == mv.markers and mv.prior.size == mv.size
    inp = qm.input_from_trial(mv, db, "Horse1_M1_trot1_kinematics", 100, 20)
    src = _LocalSource(mv)
    a = qm.reconstruct(mv, inp)
    b = qm.reconstruct_from(prior, src, inp)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.nn_poses, b.nn_poses)
    # One search per reconstructed frame (mm input: no scale estimate).
    assert int(a.valid.sum()) <= src.calls <= inp.frames and src.calls > 0
    c = qm.reconstruct_from(mv.prior, src, inp, k=16, distinct_frames=False)
    np.testing.assert_array_equal(c.poses, qm.reconstruct(mv, inp, k=16, distinct_frames=False).poses)


def test_reconstruct_from_refuses_a_malformed_source(vhdc_m1_db):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    prior = qm.MultiViewPrior.build(db, AZ, EL)
    inp = qm.Input2D(np.zeros((3, 5, 2), np.float32) + np.arange(10, dtype=np.float32).reshape(5, 2), 30.0)

    class Bad(qm.NeighbourSource):
        def knn_batch(self, queries, k, excluded):
            return np.zeros((len(queries) + 1, 1), np.int64), np.zeros((len(queries) + 1, 1), np.float32)

    with pytest.raises(qm.InvalidArgument, match="NeighbourSource.knn_batch: expected two"):
        qm.reconstruct_from(prior, Bad(), inp)
    with pytest.raises(qm.InvalidArgument, match="does not define knn_batch"):
        qm.reconstruct_from(prior, qm.NeighbourSource(), inp)


def test_recognize_2d_from_a_source_equals_cli(vhdc_m1_db):
    """Robust recognition from 2D (`recognize --from-trial`, points dropped so that the subset
    scan runs too) through the NeighbourSource interface, the prior and an entry map built
    from it: the CLI's labels."""
    args = ("--from-trial", "Horse1_M1_walk2_kinematics", "--az", 80, "--el", 10, "--drop", 0.1)
    cli = run_cli("recognize", vhdc_m1_db, *args, "--views-az", AZ, "--views-el", EL, "--json")
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    inp = qm.input_from_trial(mv, db, "Horse1_M1_walk2_kinematics", 80, 10, drop_rate=0.1)
    assert np.isnan(np.array(inp.points)).any()
    prior = qm.MultiViewPrior.build(db, AZ, EL)
    entries = prior.entry_map()
    assert entries.rows == mv.entries.rows
    assert np.array_equal(entries.row_trial, mv.entries.row_trial)
    assert np.array_equal(entries.row_frame, mv.entries.row_frame)
    src = _LocalSource(mv)
    res = qm.recognize_2d_from(prior, entries, src, inp)
    assert res.labels("lng") == [f["label"] for f in cli["frames"]]
    assert src.calls > 0
