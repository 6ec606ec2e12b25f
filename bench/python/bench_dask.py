#!/usr/bin/env python3
"""Benchmark of quadmotion.dask on a distributed.LocalCluster (1 and 2 worker processes).

Measures, for a synthetic database of --frames frames at the index rate (30 Hz):
  * the sharded multi-view index (--views views per frame): build time (wall, until every
    shard is built on its worker), memory per worker (process RSS and the index's own bytes),
    256-NN latency of one query (median and 90th percentile over --queries queries) and the
    throughput of a batch of 256-NN queries;
  * reconstruction frames/s against that database's full multi-view index replicated on each
    worker (a batch of --recon-tracks 2D tracks; timed after every worker has built its
    replica, the build time reported apart);
  * reconstruction frames/s over the sharded multi-view index (the same tracks; the client
    holds the prior part, the shards the entries): one track alone and all of them
    --recon-threads at a time, memory per worker and on the client;
and, against the VHDC session M1 (360 views), a batch of --tracks synthetic DeepLabCut tracks
(--track-frames frames each) recognised and reconstructed on 1 and 2 workers.

It prints one JSON object (also written to --out). Speed is measured here, never asserted in a
test. Run it alone on the machine: it uses both cores and several GB.

    PYTHONPATH=build/python /usr/bin/python3 bench/python/bench_dask.py --frames 100000 --out bench.json
"""
import argparse
import glob
import json
import os
import platform
import statistics
import sys
import tempfile
import time

import numpy as np

import quadmotion as qm
import quadmotion.dask as qd


def views_of(n):
    """The paper's grid (360 views) or a smaller one with about n views."""
    if n >= 360:
        return "0:10:350", "0:10:90"
    if n >= 120:
        return "0:30:330", "0:10:90"  # 12 x 10
    return "0:60:300", "0:30:90"  # 6 x 4


def make_db(path, frames, fps=30.0):
    """A synthetic database of about `frames` frames at 30 Hz (5 horses, walk and trot, 10 s trials)."""
    per_trial = int(10 * fps)
    trials = max(1, round(frames / (5 * 2 * per_trial)))
    if not os.path.exists(path):
        qm.synth_database(path, horses=5, trials=trials, seconds=10.0, fps=fps, markerset="horse-vhdc")
    return path


def cluster(n):
    import distributed

    c = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                 memory_limit=0, silence_logs=40)
    return c, distributed.Client(c)


def tracks(db_path, out_dir, n, frames, seed=1):
    """n 2D tracks (DeepLabCut prediction CSVs, y down) of the database's trials at random side views."""
    db = qm.Database.open(db_path, read_only=True)
    mv = qm.MultiViewIndex.build(db, "0:90:270", "0")  # only to project the inputs
    rng = np.random.default_rng(seed)
    names = [t.name for t in db.trials()]
    files = []
    for i in range(n):
        name = names[i % len(names)]
        inp = qm.input_from_trial(mv, db, name, float(rng.uniform(60, 120)), float(rng.uniform(0, 30)),
                                  noise_mm=5.0, seed=i + 1)
        start = int(rng.integers(0, max(1, inp.frames - frames)))
        pts = np.array(inp.points)[start:start + frames]
        pts[..., 1] *= -1
        t = qm.Track2D(np.ascontiguousarray(pts), ["head", "hoof_lf", "hoof_rf", "hoof_lh", "hoof_rh"], 30.0)
        p = os.path.join(out_dir, f"track{i:04d}.csv")
        qm.write_dlc_csv(t, p)
        files.append(p)
    return files


def warm(client, kind, db_path, sample, **options):
    """One task per worker, pinned, so that every worker builds its replica before the timing."""
    workers = sorted(client.scheduler_info()["workers"])
    func = qd.recognize_one if kind == "recognize" else qd.reconstruct_one
    defaults = dict(method="lng", set="vel", fps=30.0, k=256, window=10, markerset="") if kind == "recognize" \
        else dict(out_dir=None, k=64, fps=30.0, azimuths="0:10:350", elevations="0:10:90")
    defaults.update(options)
    t0 = time.perf_counter()
    futs = [client.submit(func, os.path.abspath(db_path), os.path.abspath(sample), defaults, workers=[w],
                          allow_other_workers=False, pure=False) for w in workers]
    client.gather(futs)
    return time.perf_counter() - t0


def bench_index(db_path, workers, views, queries, seed=3):
    az, el = views_of(views)
    c, client = cluster(workers)
    try:
        t0 = time.perf_counter()
        idx = qd.ShardedMultiViewIndex.from_database(client, db_path, az, el, n_shards=workers)
        build = time.perf_counter() - t0
        mem = idx.memory()
        db = qm.Database.open(db_path, read_only=True)
        rng = np.random.default_rng(seed)
        # Queries: database poses at views between the grid's, with noise.
        motion = db.load(db.trials()[0].id)
        pts = qm.normalised_points(motion, "horse-vhdc")
        pts = pts[rng.choice(len(pts), queries)]
        q = np.concatenate([qm.project_f2d10(pts[i:i + 1], qm.View(float(rng.uniform(0, 360)),
                                                                  float(rng.uniform(0, 60))))
                            for i in range(queries)]).astype(np.float32)
        q += rng.normal(scale=3.0, size=q.shape).astype(np.float32)
        idx.knn(q[0], 256)  # first call: connections
        lat = []
        for i in range(queries):
            t = time.perf_counter()
            idx.knn(q[i], 256)
            lat.append(time.perf_counter() - t)
        t = time.perf_counter()
        idx.knn_batch(q, 256)
        batch = time.perf_counter() - t
        out = {"workers": workers, "entries": idx.rows, "views": len(qm.ViewGrid(az, el)), "build_s": build,
               "shards": [{"rss_bytes": m["rss_bytes"], "index_bytes": m["index_bytes"], "rows": m["rows"],
                           "build_s": m["build_seconds"]} for m in mem],
               "knn256_latency_ms_median": 1e3 * statistics.median(lat),
               "knn256_latency_ms_p90": 1e3 * sorted(lat)[int(0.9 * (len(lat) - 1))],
               "knn256_batch_queries_per_s": queries / batch}
        idx.close()
        return out
    finally:
        client.close()
        c.close()


def bench_sharded_recon(db_path, files, workers, views, threads):
    """Reconstruction over the sharded index: the client holds the prior, the shards the entries.

    Times the shards' build, the prior's build on the client, one track alone (every frame a
    fan-out search) and all tracks `threads` at a time; memory per worker and on the client."""
    az, el = views_of(views)
    c, client = cluster(workers)
    try:
        rss0 = qd._rss_bytes()
        t0 = time.perf_counter()
        idx = qd.ShardedMultiViewIndex.from_database(client, db_path, az, el, n_shards=workers)
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        prior = idx.prior()
        prior_s = time.perf_counter() - t0
        inputs = [qm.input_from_file(f, map="roles", pixels_per_mm=1.0) for f in files]
        idx.reconstruct(inputs[0])  # connections, first calls
        t0 = time.perf_counter()
        one = idx.reconstruct(inputs[0])
        one_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        results = idx.reconstruct_many(inputs, threads=threads)
        many_s = time.perf_counter() - t0
        frames = sum(int(r.frames) for r in results)
        mem = idx.memory()
        out = {"workers": workers, "entries": idx.rows, "views": len(qm.ViewGrid(az, el)), "build_s": build,
               "shards": [{"rss_bytes": m["rss_bytes"], "index_bytes": m["index_bytes"], "rows": m["rows"]}
                          for m in mem],
               "client": {"prior_build_s": prior_s, "prior_bytes": int(prior.memory_bytes()),
                          "prior_frames": int(prior.frames), "rss_bytes": qd._rss_bytes(),
                          "rss_bytes_before_index": rss0},
               "one_track": {"frames": int(one.frames), "wall_s": one_s, "frames_per_s": one.frames / one_s},
               "tracks": {"files": len(inputs), "threads": threads, "frames": frames, "wall_s": many_s,
                          "frames_per_s": frames / many_s},
               "valid_frames": sum(int(r.valid.sum()) for r in results)}
        idx.close()
        return out
    finally:
        client.close()
        c.close()


def bench_batch(db_path, files, workers, kind, **options):
    c, client = cluster(workers)
    try:
        warm_s = warm(client, kind, db_path, files[0], **options)
        t0 = time.perf_counter()
        futs = qd.submit_batch(client, kind, db_path, files, **options)
        table = qd.gather_batch(client, futs, progress=False)
        wall = time.perf_counter() - t0
        frames = int(table["frames"].sum())
        rss = client.run(lambda: qd._rss_bytes())
        return {"workers": workers, "files": len(files), "frames": frames, "wall_s": wall,
                "files_per_s": len(files) / wall, "frames_per_s": frames / wall, "warm_build_s": warm_s,
                "worker_rss_bytes": sorted(rss.values())}
    finally:
        client.close()
        c.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=100000, help="database frames at 30 Hz")
    ap.add_argument("--views", type=int, default=360, help="360 (paper grid), 120 or 24")
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--recon-tracks", type=int, default=8)
    ap.add_argument("--tracks", type=int, default=200)
    ap.add_argument("--track-frames", type=int, default=56, help="median length of real DeepLabCut tracks")
    ap.add_argument("--vhdc", default=os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data",
                                                   "horse-vhdc"))
    ap.add_argument("--work", default=None, help="folder for the databases and tracks (default: a temp folder)")
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--recon-threads", type=int, default=4,
                    help="client threads reconstructing at once over the sharded index")
    ap.add_argument("--skip", default="", help="comma list of parts to skip: index, recon, sharded, batch")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="qm-bench-")
    os.makedirs(work, exist_ok=True)
    skip = set(filter(None, a.skip.split(",")))
    workers = [int(w) for w in a.workers.split(",")]
    res = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "platform": platform.platform(),
                       "load_average": os.getloadavg()},
           "args": vars(a)}
    big = make_db(os.path.join(work, f"synth_{a.frames}.qmdb"), a.frames)
    db = qm.Database.open(big, read_only=True)
    res["database"] = {"path": big, "trials": len(db.trials()), "frames_30hz": int(db.total_frames())}
    az, el = views_of(a.views)
    if "index" not in skip:
        res["multiview_index"] = [bench_index(big, w, a.views, a.queries) for w in workers]
        print(json.dumps(res["multiview_index"]), file=sys.stderr)
    if "recon" not in skip:
        tdir = os.path.join(work, "recon_tracks")
        os.makedirs(tdir, exist_ok=True)
        rfiles = tracks(big, tdir, a.recon_tracks, a.track_frames)
        res["reconstruction_big"] = [bench_batch(big, rfiles, w, "reconstruct", azimuths=az, elevations=el,
                                                 map="roles", pixels_per_mm=1.0) for w in workers]
        print(json.dumps(res["reconstruction_big"]), file=sys.stderr)
    if "sharded" not in skip:
        tdir = os.path.join(work, "recon_tracks")
        os.makedirs(tdir, exist_ok=True)
        rfiles = tracks(big, tdir, a.recon_tracks, a.track_frames)
        res["reconstruction_sharded"] = [bench_sharded_recon(big, rfiles, w, a.views, a.recon_threads)
                                         for w in workers]
        print(json.dumps(res["reconstruction_sharded"]), file=sys.stderr)
    if "batch" not in skip:
        vfiles = sorted(glob.glob(os.path.join(a.vhdc, "*_M1_*_kinematics.csv")))
        if vfiles:
            vdb = os.path.join(work, "vhdc_m1.qmdb")
            if not os.path.exists(vdb):
                d = qm.Database.create(vdb)
                qm.import_files(d, vfiles, meta_from_name="{subject}_{session}_{label}{take}_kinematics")
                del d
            # Tracks of the other session (M2) as new recordings.
            m2 = os.path.join(work, "vhdc_m2.qmdb")
            if not os.path.exists(m2):
                d = qm.Database.create(m2)
                qm.import_files(d, sorted(glob.glob(os.path.join(a.vhdc, "*_M2_*_kinematics.csv"))),
                                meta_from_name="{subject}_{session}_{label}{take}_kinematics")
                del d
            tdir = os.path.join(work, "vhdc_tracks")
            os.makedirs(tdir, exist_ok=True)
            files = tracks(m2, tdir, a.tracks, a.track_frames)
            res["batch_recognition_vhdc"] = [bench_batch(vdb, files, w, "recognize", map="roles") for w in workers]
            res["batch_reconstruction_vhdc"] = [bench_batch(vdb, files, w, "reconstruct", map="roles",
                                                            pixels_per_mm=1.0) for w in workers]
            print(json.dumps(res["batch_recognition_vhdc"] + res["batch_reconstruction_vhdc"]), file=sys.stderr)
    text = json.dumps(res, indent=2)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
