"""Features and the kNN index: bit-for-bit equal to the CLI's `search pose`, the brute-force
reference and across methods; zero-copy arrays; LNG motion search equal to `search motion`."""
import numpy as np
import pytest

import quadmotion as qm
from conftest import run_cli


def test_feature_database_views_and_index_without_copies(vhdc_db):
    db = qm.Database.open(vhdc_db, read_only=True)
    fdb = qm.build_feature_database(db, "pos")
    v = fdb.values
    assert v.shape == (fdb.rows, 15) and v.dtype == np.float32 and not v.flags["OWNDATA"]
    assert not v.flags["WRITEABLE"]
    assert fdb.row_trial.shape == (fdb.rows,) and fdb.layout["names"][0] == "head_x"
    index = qm.KnnIndex(v)
    assert index.data is not None and np.shares_memory(index.data, v)
    rows, dist = index.knn(v[5], 8)
    assert rows.dtype == np.int64 and dist.dtype == np.float32 and not rows.flags["OWNDATA"]
    assert rows[0] == 5 and dist[0] == 0.0


# The CLI searches at one rate (the trials' lowest, 60 Hz here); the module is given the same
# rate, and the queries are M1 frames, whose frame numbers are those of the 60 Hz features.
@pytest.mark.parametrize("query", [("Horse1_M1_walk1_kinematics", 100), ("Horse1_M1_trot2_kinematics", 377)])
def test_pose_knn_equals_cli_bit_for_bit(vhdc_db, query):
    trial, frame = query
    cli = run_cli("search", "pose", vhdc_db, "--query", f"{trial}:{frame}", "--k", 64, "--fps", 60, "--json")
    db = qm.Database.open(vhdc_db, read_only=True)
    fdb = qm.build_feature_database(db, "pos", 60.0)
    index = qm.KnnIndex(fdb.values)
    ti = fdb.find_trial(trial)
    q = fdb.values[fdb.row_of(ti, frame)]
    matches = qm.search_pose(fdb, index, q, 64)
    assert [(fdb.trials[m.trial_index].name, m.frame) for m in matches] == \
        [(n["trial"], n["frame"]) for n in cli["neighbours"]]
    # Distances: the CLI prints the float32 exactly (JSON round trip), so they compare with ==.
    assert [m.distance for m in matches] == [np.float32(n["distance"]) for n in cli["neighbours"]]
    rows, dist = index.knn(q, 64)
    assert rows.tolist() == [m.row for m in matches]
    assert dist.tolist() == [m.distance for m in matches]


def test_methods_and_brute_force_agree_bit_for_bit_with_ties():
    rng = np.random.default_rng(7)
    # Integer-valued data: many exact distance ties, so the tie rule is exercised.
    data = rng.integers(0, 4, size=(3000, 6)).astype(np.float32)
    queries = rng.integers(0, 4, size=(50, 6)).astype(np.float32)
    ref = [qm.brute_force_knn(data, q, 40) for q in queries]
    for method in ("kdtree", "brute", "nanoflann", "auto"):
        index = qm.KnnIndex(data, method=method, leaf_size=16)
        rows, dist = index.knn_batch(queries, 40)
        for i, (r, d) in enumerate(ref):
            assert rows[i].tolist() == r.tolist(), method
            assert dist[i].tolist() == d.tolist(), method
    # Exclusion skips whole ranges.
    index = qm.KnnIndex(data)
    rows, _ = index.knn(queries[0], 40, excluded=[(0, 1500)])
    assert rows.min() >= 1500
    r2, d2 = qm.brute_force_knn(data, queries[0], 40, excluded=[(0, 1500)])
    assert rows.tolist() == r2.tolist()


def test_any_float32_layout_builds_the_same_index():
    rng = np.random.default_rng(3)
    big = rng.normal(size=(500, 10)).astype(np.float32)
    strided = big[:, ::2]  # not contiguous: copied once
    contiguous = np.ascontiguousarray(strided)
    q = contiguous[17]
    a = qm.KnnIndex(strided).knn(q, 10)
    b = qm.KnnIndex(contiguous).knn(q, 10)
    assert a[0].tolist() == b[0].tolist() and a[1].tolist() == b[1].tolist()


def test_motion_search_equals_cli(vhdc_db):
    cli = run_cli("search", "motion", vhdc_db, "--query", "Horse1_M1_walk2_kinematics:120-180", "--k", 64, "--fps", 60,
                  "--exclude", "same-trial", "--top", 10, "--json")
    db = qm.Database.open(vhdc_db, read_only=True)
    fdb = qm.build_feature_database(db, "pos", 60.0)
    index = qm.KnnIndex(fdb.values)
    ti = fdb.find_trial("Horse1_M1_walk2_kinematics")
    t = fdb.trials[ti]
    q = fdb.values[t.first_row + 120:t.first_row + 181]
    res = qm.search_motion(fdb, index, q, k=64, top=10, exclude="same-trial", query_trial_index=ti)
    assert res.full_paths == cli["full_paths"]
    got = [(fdb.trials[m.trial_index].name, m.start, m.end) for m in res.matches]
    assert got == [(m["trial"], m["start"], m["end"]) for m in cli["matches"]]
    np.testing.assert_allclose([m.cost for m in res.matches], [m["cost"] for m in cli["matches"]], rtol=1e-12)
    assert all(fdb.trials[m.trial_index].name != t.name for m in res.matches)
    # Near-duplicate merging: the same counts as the CLI's, and -1 merges overlapping paths only.
    assert [m.merged for m in res.matches] == [m["merged"] for m in cli["matches"]]
    assert res.merged == cli["merged"] == sum(m.merged for m in res.matches)
    tight = qm.search_motion(fdb, index, q, k=64, top=0, exclude="same-trial", query_trial_index=ti, merge_gap=-1)
    assert sum(m.merged_adjacent for m in tight.matches) == 0
    assert tight.full_paths == len(tight.matches) + tight.merged


def test_features_of_a_motion(vhdc_files):
    m = qm.read_motion(vhdc_files[0])
    f = qm.compute_features(m, "horse-vhdc", "vel", fps=30.0)
    assert f.dim == 15 and f.fps == 30.0 and f.num_valid() == f.frames
    pts = qm.normalised_points(m, "horse-vhdc")
    assert pts.shape == (m.num_frames, 5, 3)
    p = qm.compute_features(m, "horse-vhdc", "pos")
    np.testing.assert_array_equal(p.values.reshape(-1, 5, 3), pts)
