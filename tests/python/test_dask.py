"""quadmotion.dask on a distributed.LocalCluster of 2 worker processes: sharded answers equal
the one-process answers exactly (ties included); a batch survives a worker killed in the
middle of it with every file's result exactly once."""
import os
import shutil
import signal
import time

import numpy as np
import pytest

import quadmotion as qm

distributed = pytest.importorskip("distributed")
qd = pytest.importorskip("quadmotion.dask")

AZ, EL = "0:30:330", "0:30:60"


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                       memory_limit="3GiB", silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_merge_topk_breaks_ties_by_row():
    a = (np.array([5, 9]), np.array([1.0, 2.0], np.float32))
    b = (np.array([2, 7]), np.array([1.0, 2.0], np.float32))
    rows, dist = qd.merge_topk([a, b], 3)
    assert rows.tolist() == [2, 5, 7] and dist.tolist() == [1.0, 1.0, 2.0]


def test_split_trials_is_contiguous_and_balanced():
    parts = qd.split_trials([100, 100, 100, 100, 400], 2)
    assert parts == [[0, 1, 2, 3], [4]]
    assert qd.split_trials([5], 3) == [[0]]
    assert sum(len(p) for p in qd.split_trials(list(range(1, 30)), 4)) == 29


def test_sharded_arrays_equal_one_process_with_ties(client):
    rng = np.random.default_rng(11)
    arrays = [rng.integers(0, 3, size=(n, 5)).astype(np.float32) for n in (300, 50, 700, 20, 400, 230)]
    sharded = qd.ShardedPoseIndex.from_arrays(client, arrays)
    assert len(sharded.actors) == 2
    whole = qm.KnnIndex(np.concatenate(arrays))
    queries = rng.integers(0, 3, size=(40, 5)).astype(np.float32)
    rows, dist = sharded.knn_batch(queries, 50)
    ref_r, ref_d = whole.knn_batch(queries, 50)
    assert rows.tolist() == ref_r.tolist() and dist.tolist() == ref_d.tolist()
    r1, d1 = sharded.knn(queries[3], 50, excluded=[(100, 900)])
    e1, f1 = whole.knn(queries[3], 50, excluded=[(100, 900)])
    assert r1.tolist() == e1.tolist() and d1.tolist() == f1.tolist()


def test_sharded_pose_index_from_database_equals_one_process(client, vhdc_db):
    sharded = qd.ShardedPoseIndex.from_database(client, vhdc_db, set="pos")
    db = qm.Database.open(vhdc_db, read_only=True)
    fdb = qm.build_feature_database(db, "pos")
    whole = qm.KnnIndex(fdb.values)
    assert sharded.rows == fdb.rows
    rng = np.random.default_rng(5)
    q = fdb.values[rng.choice(fdb.rows, 30, replace=False)] + rng.normal(scale=5, size=(30, 15)).astype(np.float32)
    q = q.astype(np.float32)
    rows, dist = sharded.knn_batch(q, 64)
    ref_r, ref_d = whole.knn_batch(q, 64)
    assert rows.tolist() == ref_r.tolist() and dist.tolist() == ref_d.tolist()
    ex = qm.excluded_rows(fdb, "same-session", trial_index=0)
    r1, d1 = sharded.knn(q[0], 64, excluded=ex.ranges)
    e1, f1 = whole.knn(q[0], 64, excluded=ex)
    assert r1.tolist() == e1.tolist() and d1.tolist() == f1.tolist()
    mem = sharded.memory()
    assert len(mem) == 2 and sum(m["rows"] for m in mem) == fdb.rows
    assert len({m["worker_pid"] for m in mem}) == 2


def test_sharded_multiview_index_equals_one_process(client, vhdc_m1_db):
    sharded = qd.ShardedMultiViewIndex.from_database(client, vhdc_m1_db, AZ, EL)
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    assert sharded.rows == mv.size
    rng = np.random.default_rng(2)
    pts = mv.points.values[rng.choice(mv.frames, 25, replace=False)].reshape(-1, 5, 3)
    q = np.concatenate([qm.project_f2d10(pts, qm.View(a, e)) for a, e in ((75, 5), (200, 40))])
    rows, dist = sharded.knn_batch(q, 256)
    ref_r, ref_d = mv.knn_batch(q, 256)
    assert rows.tolist() == ref_r.tolist() and dist.tolist() == ref_d.tolist()


def _m2_copies(vhdc_files, tmp_path, copies):
    files = []
    for c in range(copies):
        for f in vhdc_files:
            if "_M2_" in f:
                dst = tmp_path / f"c{c}_{os.path.basename(f)}"
                shutil.copy(f, dst)
                files.append(str(dst))
    return files


def test_batch_recognition_equals_one_process(client, vhdc_m1_db, vhdc_files, tmp_path):
    files = _m2_copies(vhdc_files, tmp_path, 1)
    table = qd.recognize_files(client, vhdc_m1_db, files, progress=False)
    assert table["file"].tolist() == files
    for row in table.itertuples():
        local = qd.recognize_one(os.path.abspath(vhdc_m1_db), row.file,
                                 dict(method="lng", set="vel", fps=30.0, k=256, window=10, markerset=""))
        assert row.labels == local["labels"] and row.label == local["label"]
        assert row.summary == local["summary"] and row.frames == 300


def test_worker_killed_mid_batch_is_retried_and_nothing_is_lost_or_doubled(client, vhdc_m1_db, vhdc_files, tmp_path):
    files = _m2_copies(vhdc_files, tmp_path, 5)  # 30 files
    futures = qd.submit_batch(client, "recognize", vhdc_m1_db, files)
    pids = client.run(os.getpid)
    # Wait until the batch is under way, then kill a worker that is processing a task.
    victim, busy = None, []
    deadline = time.time() + 120
    while time.time() < deadline:
        done = sum(f.done() for f in futures)
        processing = client.processing()
        candidates = [(w, keys) for w, keys in processing.items() if keys]
        if done >= 2 and candidates:
            victim, busy = candidates[0]
            break
        time.sleep(0.05)
    assert victim is not None, "the batch finished before a worker could be killed"
    assert sum(f.done() for f in futures) < len(files)
    os.kill(pids[victim], signal.SIGKILL)
    table = qd.gather_batch(client, futures, progress=False)
    assert len(table) == len(files)
    assert table["file"].tolist() == [os.path.abspath(f) for f in files]
    assert table["file"].is_unique
    # The tasks that were running on the killed worker completed elsewhere or after its restart.
    killed_keys = set(busy)
    by_key = {f.key: f for f in futures}
    assert killed_keys and all(by_key[k].status == "finished" for k in killed_keys if k in by_key)
    assert pids[victim] not in set(table.loc[[k in killed_keys for k in [f.key for f in futures]], "worker_pid"])
    # And every answer is the one-process answer.
    opts = dict(method="lng", set="vel", fps=30.0, k=256, window=10, markerset="")
    local = {}
    for row in table.itertuples():
        base = os.path.basename(row.file).split("_", 1)[1]
        if base not in local:
            local[base] = qd.recognize_one(os.path.abspath(vhdc_m1_db), row.file, opts)["labels"]
        assert row.labels == local[base]


def test_batch_reconstruction(client, vhdc_m1_db, vhdc_files, tmp_path):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    # 2D tracks of the other session, written as DeepLabCut predictions at a side view.
    full = qm.Database.create(str(tmp_path / "m2.qmdb"))
    qm.import_files(full, [f for f in vhdc_files if "_M2_" in f][:2],
                    meta_from_name="{subject}_{session}_{label}{take}_kinematics")
    mv2 = qm.MultiViewIndex.build(full, AZ, EL)
    files = []
    for t in full.trials():
        inp = qm.input_from_trial(mv2, full, t.name, 90, 0)
        pts = np.array(inp.points)[:60]
        pts[..., 1] *= -1  # image y points down in a DeepLabCut file
        track = qm.Track2D(pts.copy(), ["head", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh"], 30.0)
        p = str(tmp_path / f"{t.name}.2d.csv")
        qm.write_dlc_csv(track, p)
        files.append(p)
    table = qd.reconstruct_files(client, vhdc_m1_db, files, out_dir=str(tmp_path / "out"), azimuths=AZ,
                                 elevations=EL, map="roles", pixels_per_mm=1.0, progress=False)
    assert table["file"].tolist() == files
    for row in table.itertuples():
        local = qm.reconstruct(mv, qm.input_from_file(row.file, map="roles", pixels_per_mm=1.0))
        np.testing.assert_array_equal(row.poses, local.poses)
        assert row.valid_frames == int(local.valid.sum()) > 0
        assert os.path.exists(row.output)


def test_sharded_reconstruction_equals_one_process(client, vhdc_m1_db):
    """The client holds the prior (poses, no entries), the shards the entries: the
    reconstruction equals the one-process one exactly (known and estimated scale)."""
    sharded = qd.ShardedMultiViewIndex.from_database(client, vhdc_m1_db, AZ, EL)
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    prior = sharded.prior()
    assert prior.size == mv.size == sharded.rows and prior.frames == mv.frames
    assert prior.memory_bytes() < mv.memory_bytes() / 10
    rng = np.random.default_rng(4)
    for r in rng.choice(mv.size, 300, replace=False).tolist():
        assert prior.entry(r).tobytes() == mv.entry(r).tobytes()
        assert prior.pose_row(r) == mv.pose_row(r) and prior.view_of(r) == mv.view_of(r)
    # A database trial from a side view, its own trial excluded (mm input: known scale).
    inp = qm.input_from_trial(mv, db, "Horse1_M1_walk2_kinematics", 80, 10)
    arr = qm.Input2D(np.array(inp.points)[:60], inp.fps, trunk=np.array(inp.trunk)[:60])
    a = qm.reconstruct(mv, arr, excluded=inp.excluded)
    b = sharded.reconstruct(arr, excluded=inp.excluded)
    assert int(a.valid.sum()) == 60
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.views, b.views)
    # Unknown scale (pixels): the scale estimate's batches go to the shards too.
    px = qm.Input2D((np.array(inp.points)[60:100] * 0.37).astype(np.float32), inp.fps,
                    trunk=(np.array(inp.trunk)[60:100] * 0.37).astype(np.float32), units="normalised")
    c = qm.reconstruct(mv, px, excluded=inp.excluded)
    d, e = sharded.reconstruct_many([px, arr], threads=2, excluded=inp.excluded)
    np.testing.assert_array_equal(c.poses, d.poses)
    np.testing.assert_array_equal(c.scales, d.scales)
    np.testing.assert_array_equal(a.poses, e.poses)
    assert 0.3 < 1.0 / float(np.mean(d.scales)) < 0.45  # mm per pixel found near 1 / 0.37


def test_sharded_recognition_2d_equals_cli(client, vhdc_m1_db):
    from conftest import run_cli

    args = ("--from-trial", "Horse1_M1_walk2_kinematics", "--az", 80, "--el", 10, "--drop", 0.1)
    cli = run_cli("recognize", vhdc_m1_db, *args, "--views-az", AZ, "--views-el", EL, "--json")
    sharded = qd.ShardedMultiViewIndex.from_database(client, vhdc_m1_db, AZ, EL)
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    mv = qm.MultiViewIndex.build(db, AZ, EL)
    inp = qm.input_from_trial(mv, db, "Horse1_M1_walk2_kinematics", 80, 10, drop_rate=0.1)
    res = sharded.recognize_2d(inp)
    assert res.labels("lng") == [f["label"] for f in cli["frames"]]

    class Local(qm.NeighbourSource):
        def knn_batch(self, queries, k, excluded):
            return mv.knn_batch(queries, k, excluded)

    local = qm.recognize_2d_from(mv.prior, mv.entries, Local(), inp)
    assert res.labels("knn") == local.labels("knn") and res.labels("lng") == local.labels("lng")
