"""quadmotion on Dask distributed: sharded kNN indexes and batches of files.

Two structures outgrow one machine: the multi-view 2D index (every database frame at every
view: 360 entries of 10 floats per frame) and the batches of tracked recordings a lab wants
classified or reconstructed. This module puts both on a ``distributed.Client``:

* ``ShardedPoseIndex`` and ``ShardedMultiViewIndex``: the database's trials are split into
  shards (contiguous in database order, balanced by frames); each shard is a Dask actor that
  builds its part of the index *on its worker*, from the database file (read there: the file
  must be on a filesystem every worker sees) or from arrays sent to it. A search fans out to
  every shard and merges their top k by (distance, global row). Global rows are the rows the
  one-process index gives (``build_feature_database(db)`` / ``MultiViewIndex.build(db)``), and
  inside a shard the local row order is the global one, so each shard's top k is the top k of
  its rows under the same tie rule and the merged answer is the one-process answer exactly,
  ties included. ``ShardedMultiViewIndex.reconstruct`` / ``recognize_2d`` run the library's
  reconstructor and 2D recogniser on the client with their neighbours from the shards: the
  client holds only the prior part (``MultiViewPrior``: poses and five points, no entries).
* ``recognize_files`` and ``reconstruct_files``: one Dask task per file (``retries`` against
  workers that die; a task's result is keyed by its file, so a rerun replaces and never
  doubles it), each worker building the database's index once and reusing it for every file
  it gets; results are gathered into one pandas DataFrame, with Dask's progress bar.

The C++ searches release the GIL, so a worker's threads search in parallel.
"""
from __future__ import annotations

import math
import os
import threading
import time
from typing import Any, Iterable, Sequence

import numpy as np

from . import _quadmotion as qm

__all__ = [
    "ShardedPoseIndex",
    "ShardedMultiViewIndex",
    "merge_topk",
    "split_trials",
    "recognize_files",
    "reconstruct_files",
    "batch_table",
    "submit_batch",
    "gather_batch",
]


# ---------------------------------------------------------------------------------------
# merging and splitting


def merge_topk(parts: Iterable[tuple[np.ndarray, np.ndarray]], k: int) -> tuple[np.ndarray, np.ndarray]:
    """The k smallest (distance, row) pairs of several shards' answers (one query).

    Each part is (global rows int64, distances float32). Sorting by distance, then row, is
    the library's own order (index.hpp), so ties come out as one process gives them.
    """
    parts = list(parts)
    if not parts:
        return np.empty(0, np.int64), np.empty(0, np.float32)
    rows = np.concatenate([np.asarray(p[0], np.int64) for p in parts])
    dist = np.concatenate([np.asarray(p[1], np.float32) for p in parts])
    order = np.lexsort((rows, dist))[:k]
    return rows[order], dist[order]


def merge_topk_batch(parts: Sequence[tuple[np.ndarray, np.ndarray]], k: int) -> tuple[np.ndarray, np.ndarray]:
    """merge_topk for (n, k_s) answers of n queries per shard; rows -1 (padding) are dropped."""
    rows = np.concatenate([np.asarray(p[0], np.int64) for p in parts], axis=1)
    dist = np.concatenate([np.asarray(p[1], np.float32) for p in parts], axis=1)
    n = rows.shape[0]
    kk = min(k, rows.shape[1])
    out_r = np.full((n, kk), -1, np.int64)
    out_d = np.full((n, kk), np.inf, np.float32)
    for i in range(n):
        keep = rows[i] >= 0
        r, d = rows[i][keep], dist[i][keep]
        order = np.lexsort((r, d))[:kk]
        out_r[i, : len(order)] = r[order]
        out_d[i, : len(order)] = d[order]
    return out_r, out_d


def split_trials(frames: Sequence[int], shards: int) -> list[list[int]]:
    """Positions 0..n-1 of trials split into `shards` contiguous runs of about equal frames.

    Contiguous runs keep every shard's local row order equal to the global one.
    """
    n = len(frames)
    shards = max(1, min(shards, n))
    total = float(sum(frames))
    out: list[list[int]] = [[] for _ in range(shards)]
    acc = 0.0
    for i, f in enumerate(frames):
        # The shard whose share of the frames this trial's middle falls in.
        s = min(shards - 1, int((acc + f / 2.0) / total * shards)) if total > 0 else i * shards // n
        out[s].append(i)
        acc += f
    # Never leave a shard empty while another has two trials.
    for s in range(shards):
        if not out[s]:
            donor = max(range(shards), key=lambda j: len(out[j]))
            if len(out[donor]) < 2:
                continue
            # Move the donor's boundary trial to keep runs contiguous.
            if donor < s:
                out[s].insert(0, out[donor].pop())
            else:
                out[s].append(out[donor].pop(0))
    return [sorted(x) for x in out if x]


def _local_ranges(excluded, g_first: np.ndarray, l_first: np.ndarray, counts: np.ndarray):
    """Global excluded row ranges -> this shard's local ranges."""
    out = []
    if not excluded:
        return out
    for a, b in excluded:
        for gf, lf, n in zip(g_first, l_first, counts):
            lo, hi = max(a, gf), min(b, gf + n)
            if lo < hi:
                out.append((int(lf + lo - gf), int(lf + hi - gf)))
    return out


def _rss_bytes() -> int:
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:  # pragma: no cover
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


# ---------------------------------------------------------------------------------------
# shards (Dask actors: they live on one worker and keep the C++ index in its memory)


def _load_motions(db_path: str, trial_ids: Sequence[int], markerset: str) -> tuple[list, str]:
    db = qm.Database.open(db_path, read_only=True)
    motions, sets = [], set()
    for tid in trial_ids:
        info = db.trial(int(tid))
        m = db.load(int(tid))
        m.meta.name = info.name
        m.meta.subject, m.meta.session, m.meta.label, m.meta.take = info.subject, info.session, info.label, info.take
        motions.append(m)
        sets.add(info.markerset)
    if not markerset:
        if len(sets) != 1:
            raise qm.InvalidArgument(
                f"quadmotion: {db_path}: the trials use several marker sets ({', '.join(sorted(sets))}); "
                "give markerset=")
        markerset = sets.pop()
    return motions, markerset


class _Shard:
    """State shared by both shard kinds: local trial table and the local -> global row map."""

    def _set_table(self, l_first, counts):
        self.l_first = np.asarray(l_first, np.int64)
        self.counts = np.asarray(counts, np.int64)
        self.g_first = None

    def table(self):
        """(rows per local trial), in the shard's trial order."""
        return self.counts.tolist()

    def set_offsets(self, g_first):
        self.g_first = np.asarray(g_first, np.int64)
        return True

    def _to_global(self, rows: np.ndarray) -> np.ndarray:
        rows = np.asarray(rows, np.int64)
        out = np.full(rows.shape, -1, np.int64)
        ok = rows >= 0
        t = np.searchsorted(self.l_first, rows[ok], side="right") - 1
        out[ok] = self.g_first[t] + (rows[ok] - self.l_first[t])
        return out

    def knn(self, query, k, excluded=None):
        ex = _local_ranges(excluded, self.g_first, self.l_first, self.counts)
        r, d = self._index_knn(np.asarray(query, np.float32), int(k), ex or None)
        return self._to_global(np.array(r)), np.array(d)

    def knn_batch(self, queries, k, excluded=None):
        ex = _local_ranges(excluded, self.g_first, self.l_first, self.counts)
        r, d = self._index_knn_batch(np.asarray(queries, np.float32), int(k), ex or None)
        return self._to_global(r), d

    def memory(self):
        return {"rss_bytes": _rss_bytes(), "index_bytes": int(self._index_bytes()), "rows": int(self.counts.sum()),
                "build_seconds": self.build_seconds, "worker_pid": os.getpid()}


class PoseShard(_Shard):
    """A pose kNN index over some trials' features, built on the worker that holds it."""

    def __init__(self, db_path=None, trial_ids=None, arrays=None, set="pos", fps=0.0, markerset=""):
        t0 = time.perf_counter()
        if arrays is not None:
            self.values = np.ascontiguousarray(np.concatenate([np.asarray(a, np.float32) for a in arrays]))
            counts = [len(a) for a in arrays]
        else:
            motions, ms = _load_motions(db_path, trial_ids, markerset)
            self.fdb = qm.build_feature_database_from_motions(motions, ms, set, fps)
            del motions
            self.values = self.fdb.values
            counts = [t.num_rows for t in self.fdb.trials]
        l_first = np.concatenate([[0], np.cumsum(counts)[:-1]]) if counts else []
        self._set_table(l_first, counts)
        self.index = qm.KnnIndex(self.values)
        self.build_seconds = time.perf_counter() - t0

    def _index_knn(self, q, k, ex):
        return self.index.knn(q, k, ex)

    def _index_knn_batch(self, q, k, ex):
        return self.index.knn_batch(q, k, ex)

    def _index_bytes(self):
        return self.index.memory_bytes() + self.values.nbytes


class MultiViewShard(_Shard):
    """A multi-view 2D index over some trials, built on the worker that holds it."""

    def __init__(self, db_path, trial_ids, azimuths="0:10:350", elevations="0:10:90", fps=30.0, markerset=""):
        t0 = time.perf_counter()
        motions, ms = _load_motions(db_path, trial_ids, markerset)
        self.mv = qm.MultiViewIndex.build_from_motions(motions, ms, azimuths, elevations, fps)
        del motions
        # Pseudo-trials (trial, view) are trial-major: a trial's entries are one run.
        n = len(trial_ids)
        counts = [0] * n
        first = [None] * n
        for t in self.mv.entries.trials:
            i = int(t.id) - 1  # in-memory builds number the motions 1..n
            counts[i] += t.num_rows
            if first[i] is None or t.first_row < first[i]:
                first[i] = t.first_row
        self._set_table([f if f is not None else 0 for f in first], counts)
        self.build_seconds = time.perf_counter() - t0

    def _index_knn(self, q, k, ex):
        return self.mv.knn(q, k, ex)

    def _index_knn_batch(self, q, k, ex):
        return self.mv.knn_batch(q, k, ex)

    def _index_bytes(self):
        return self.mv.memory_bytes()

    def describe(self, global_rows):
        """(trial id position, frame, view) of global entry rows held by this shard."""
        g = np.asarray(global_rows, np.int64)
        t = np.searchsorted(self.g_first, g, side="right") - 1
        local = self.l_first[t] + (g - self.g_first[t])
        ent = self.mv.entries
        row_trial = ent.row_trial
        row_frame = ent.row_frame
        views = np.array([self.mv.view_of(int(r)) for r in local], np.int32)
        return t, row_frame[local], views, row_trial[local]


# ---------------------------------------------------------------------------------------
# client-side sharded indexes


class _ShardedIndex:
    def __init__(self, client, actors, workers, trial_ids, dim):
        self.client = client
        self.actors = actors
        self.workers = workers
        self.trial_ids = trial_ids  # per shard: the database trial ids (or array positions) it holds
        self.dim = dim
        tables = [a.table().result() for a in actors]
        counts_in_order = [c for t in tables for c in t]
        g = np.concatenate([[0], np.cumsum(counts_in_order)[:-1]]).astype(np.int64)
        at = 0
        futs = []
        self.shard_first = []
        for a, t in zip(actors, tables):
            self.shard_first.append(g[at : at + len(t)])
            futs.append(a.set_offsets(g[at : at + len(t)].tolist()))
            at += len(t)
        for f in futs:
            f.result()
        self.rows = int(sum(counts_in_order))

    @staticmethod
    def _workers(client, n_shards, workers):
        if workers is None:
            workers = sorted(client.scheduler_info()["workers"])
        if not workers:
            raise qm.InvalidArgument("quadmotion.dask: the client has no workers")
        if n_shards is None:
            n_shards = len(workers)
        return [workers[s % len(workers)] for s in range(n_shards)], n_shards

    def knn(self, query, k: int, excluded=None):
        """The k nearest rows of one query over all shards: (global rows, distances)."""
        q = np.ascontiguousarray(query, np.float32)
        futs = [a.knn(q, k, excluded) for a in self.actors]
        return merge_topk([f.result() for f in futs], k)

    def knn_batch(self, queries, k: int, excluded=None):
        """kNN of every row of `queries` (n, dim): (rows (n, k), distances (n, k))."""
        q = np.ascontiguousarray(queries, np.float32)
        futs = [a.knn_batch(q, k, excluded) for a in self.actors]
        return merge_topk_batch([f.result() for f in futs], k)

    def memory(self) -> list[dict]:
        """Per shard: its worker, process RSS, index bytes, rows and build seconds."""
        out = []
        for w, a in zip(self.workers, self.actors):
            d = a.memory().result()
            d["worker"] = w
            out.append(d)
        return out

    def close(self):
        """Releases the shards (their workers free the memory)."""
        self.actors = []


class ShardedPoseIndex(_ShardedIndex):
    """A pose kNN index whose shards live on Dask workers (see the module docstring).

    Rows are the one-process FeatureDatabase's rows (``build_feature_database(db, set, fps)``)
    or, from arrays, the rows of ``numpy.concatenate(arrays)``.
    """

    @classmethod
    def from_database(cls, client, db_path: str, set: str = "pos", fps: float = 0.0, markerset: str = "",
                      n_shards: int | None = None, workers: Sequence[str] | None = None) -> "ShardedPoseIndex":
        """Shards the trials of the database file at `db_path` (read on each worker)."""
        db_path = os.path.abspath(db_path)
        db = qm.Database.open(db_path, read_only=True)
        trials = db.trials()
        where, n_shards = cls._workers(client, n_shards, workers)
        parts = split_trials([t.frames for t in trials], n_shards)
        actors, ids = [], []
        for s, part in enumerate(parts):
            tid = [trials[i].id for i in part]
            fut = client.submit(PoseShard, db_path, tid, None, set, fps, markerset, actor=True, workers=[where[s]],
                                allow_other_workers=False, pure=False)
            actors.append(fut)
            ids.append(tid)
        actors = [f.result() for f in actors]
        return cls(client, actors, where[: len(parts)], ids, qm.feature_dim(set))

    @classmethod
    def from_arrays(cls, client, arrays: Sequence[np.ndarray], n_shards: int | None = None,
                    workers: Sequence[str] | None = None) -> "ShardedPoseIndex":
        """Shards a list of (rows_i, dim) float32 arrays (one per trial, in global order)."""
        arrays = [np.ascontiguousarray(a, np.float32) for a in arrays]
        if not arrays:
            raise qm.InvalidArgument("quadmotion.dask: from_arrays needs at least one array")
        dim = arrays[0].shape[1]
        where, n_shards = cls._workers(client, n_shards, workers)
        parts = split_trials([len(a) for a in arrays], n_shards)
        actors = []
        for s, part in enumerate(parts):
            data = client.scatter([arrays[i] for i in part], workers=[where[s]])
            actors.append(client.submit(PoseShard, None, None, data, actor=True, workers=[where[s]],
                                        allow_other_workers=False, pure=False))
        actors = [f.result() for f in actors]
        return cls(client, actors, where[: len(parts)], parts, dim)


class _ShardedNeighbours(qm.NeighbourSource):
    """The sharded index as the reconstructor's NeighbourSource (searches fan out, top k merged)."""

    def __init__(self, sharded: "ShardedMultiViewIndex"):
        super().__init__()
        self.sharded = sharded

    def knn_batch(self, queries, k, excluded):
        return self.sharded.knn_batch(queries, k, excluded)


class ShardedMultiViewIndex(_ShardedIndex):
    """The multi-view 2D index sharded by trials over Dask workers.

    Entry rows are those of ``MultiViewIndex.build(db, azimuths, elevations, fps)``. The
    shards hold the entries; the client holds the prior part (``prior()``: the frames' 3D
    poses and five points, no entries) and reconstructs with the shards' neighbours
    (``reconstruct``, ``reconstruct_many``): the answer equals ``quadmotion.reconstruct`` over
    the one-process index.
    """

    _build_args: tuple = ()
    _prior = None
    _entry_map = None

    @classmethod
    def from_database(cls, client, db_path: str, azimuths: str = "0:10:350", elevations: str = "0:10:90",
                      fps: float = 30.0, markerset: str = "", n_shards: int | None = None,
                      workers: Sequence[str] | None = None) -> "ShardedMultiViewIndex":
        db_path = os.path.abspath(db_path)
        db = qm.Database.open(db_path, read_only=True)
        trials = db.trials()
        where, n_shards = cls._workers(client, n_shards, workers)
        parts = split_trials([t.frames for t in trials], n_shards)
        futs, ids = [], []
        for s, part in enumerate(parts):
            tid = [trials[i].id for i in part]
            futs.append(client.submit(MultiViewShard, db_path, tid, azimuths, elevations, fps, markerset, actor=True,
                                      workers=[where[s]], allow_other_workers=False, pure=False))
            ids.append(tid)
        actors = [f.result() for f in futs]
        out = cls(client, actors, where[: len(parts)], ids, 10)
        out._build_args = (db_path, azimuths, elevations, fps, markerset)
        return out

    def prior(self) -> qm.MultiViewPrior:
        """The client's part: ``MultiViewPrior.build`` of the same database file and grid (built
        once, on the client; per database frame its pose, five points and row maps, no entries)."""
        if self._prior is None:
            if not self._build_args:
                raise qm.InvalidArgument("quadmotion.dask: prior() needs an index made by from_database")
            db_path, azimuths, elevations, fps, markerset = self._build_args
            prior = qm.MultiViewPrior.build(qm.Database.open(db_path, read_only=True), azimuths, elevations, fps,
                                            markerset)
            if prior.size != self.rows:
                raise qm.Error(f"quadmotion.dask: {db_path}: the prior has {prior.size} entries, the shards "
                               f"{self.rows} (the database changed after the shards were built)")
            self._prior = prior
        return self._prior

    def neighbour_source(self) -> qm.NeighbourSource:
        """The shards as a ``quadmotion.NeighbourSource`` (for ``quadmotion.reconstruct_from``)."""
        return _ShardedNeighbours(self)

    def reconstruct(self, input, map: str = "", camera: str = "ortho", pixels_per_mm: float = 0.0,
                    likelihood: float = 0.0, **options) -> qm.ReconstructionResult:
        """Reconstructs a 2D input (an ``Input2D`` or a track file) with the shards' neighbours.

        The same as ``quadmotion.reconstruct(mv, input, **options)`` over the one-process index
        (options: k, alpha, beta, gamma, scale, refine_view, ..., excluded in global entry rows);
        a file is read as ``quadmotion.input_from_file(path, map, camera, pixels_per_mm=...,
        likelihood=...)``. Each frame is one fan-out search (frames depend on the frames
        before them); ``reconstruct_many`` overlaps several inputs.
        """
        if isinstance(input, (str, os.PathLike)):
            input = qm.input_from_file(str(input), map=map, camera=camera, pixels_per_mm=pixels_per_mm,
                                       likelihood=likelihood)
        return qm.reconstruct_from(self.prior(), self.neighbour_source(), input, **options)

    def entry_map(self):
        """The entries' RowMap on the client (``prior().entry_map()``, built once; 8 B per entry):
        what the LNG of recognition from 2D needs."""
        if getattr(self, "_entry_map", None) is None:
            self._entry_map = self.prior().entry_map()
        return self._entry_map

    def recognize_2d(self, input, map: str = "", camera: str = "ortho", pixels_per_mm: float = 0.0,
                     likelihood: float = 0.0, **options):
        """Recognition from 2D as ``quadmotion recognize --input2d`` (``recognize_2d_from``) with the
        shards' neighbours: the kNN searches fan out, the client holds the prior and the entry map
        and scans the prior's poses for frames with a missing point. Options: k, window, s_max,
        min_votes, margin, scale, min_likelihood, smooth_seconds, excluded (global entry rows)."""
        if isinstance(input, (str, os.PathLike)):
            input = qm.input_from_file(str(input), map=map, camera=camera, pixels_per_mm=pixels_per_mm,
                                       likelihood=likelihood)
        return qm.recognize_2d_from(self.prior(), self.entry_map(), self.neighbour_source(), input, **options)

    def reconstruct_many(self, inputs: Sequence, threads: int = 4, **options) -> list:
        """``reconstruct`` of every input, `threads` at a time on the client (their searches
        overlap on the shards), results in the inputs' order."""
        from concurrent.futures import ThreadPoolExecutor

        self.prior()
        with ThreadPoolExecutor(max_workers=max(1, int(threads))) as pool:
            return list(pool.map(lambda x: self.reconstruct(x, **options), inputs))


# ---------------------------------------------------------------------------------------
# batches

_CACHE: dict = {}
_CACHE_LOCK = threading.Lock()


def _cached(key, build):
    """One object per worker process and key (an index built once, reused by every task)."""
    with _CACHE_LOCK:
        if key not in _CACHE:
            _CACHE[key] = build()
        return _CACHE[key]


def _pose_db(db_path, set, fps, markerset):
    def build():
        db = qm.Database.open(db_path, read_only=True)
        fdb = qm.build_feature_database(db, set, fps, markerset)
        return fdb, qm.KnnIndex(fdb.values), db.trials()[0].markerset
    return _cached(("pose", db_path, set, fps, markerset), build)


def _multiview(db_path, azimuths, elevations, fps, markerset):
    def build():
        db = qm.Database.open(db_path, read_only=True)
        return qm.MultiViewIndex.build(db, azimuths, elevations, fps, markerset)
    return _cached(("mv", db_path, azimuths, elevations, fps, markerset), build)


def _is_2d(path: str) -> bool:
    return qm.detect_format(path) in ("dlc", "csv2d")


def recognize_one(db_path: str, path: str, options: dict) -> dict:
    """Recognises one file (a 3D motion file, or a 2D track through the multi-view index)."""
    t0 = time.perf_counter()
    o = dict(options)
    method = o.pop("method", "lng")
    k, window = o.pop("k", 256), o.pop("window", 10)
    if _is_2d(path):
        mv = _multiview(db_path, o.get("azimuths", "0:10:350"), o.get("elevations", "0:10:90"), o.get("fps", 30.0),
                        o.get("markerset", ""))
        inp = qm.input_from_file(path, map=o.get("map", ""), camera=o.get("camera", "ortho"),
                                 likelihood=o.get("likelihood", 0.0))
        res = qm.recognize_2d(mv, inp, k=k, window=window)
        kind = "2d"
    else:
        fdb, index, stored_set = _pose_db(db_path, o.get("set", "vel"), o.get("fps", 30.0), o.get("markerset", ""))
        motion = qm.read_motion(path)
        ms = o.get("markerset", "")
        if not ms:
            found = qm.detect_markerset(motion.markers)
            if found is None:
                raise qm.InvalidArgument(f"quadmotion: {path}: cannot tell the marker set; give markerset=")
            ms = found.name
        q = qm.compute_features(motion, ms, o.get("set", "vel"), o.get("fps", 30.0))
        res = qm.recognize(fdb, index, q, k=k, window=window, gate_quantile=o.get("gate_quantile", 0.99),
                           session=motion.meta.session, subject=motion.meta.subject)
        kind = "3d"
    labels = res.labels(method)
    summary = res.summary(method)
    best = max(summary.items(), key=lambda kv: (kv[1], kv[0] != "unknown"))[0] if summary else "unknown"
    return {"file": path, "kind": kind, "frames": len(labels), "label": best, "summary": summary, "labels": labels,
            "seconds": time.perf_counter() - t0, "worker_pid": os.getpid()}


def reconstruct_one(db_path: str, path: str, options: dict) -> dict:
    """Reconstructs one 2D file; writes <out_dir>/<stem>.csv when out_dir is given."""
    t0 = time.perf_counter()
    o = dict(options)
    mv = _multiview(db_path, o.get("azimuths", "0:10:350"), o.get("elevations", "0:10:90"), o.get("fps", 30.0),
                    o.get("markerset", ""))
    inp = qm.input_from_file(path, map=o.get("map", ""), camera=o.get("camera", "ortho"),
                             pixels_per_mm=o.get("pixels_per_mm", 0.0), likelihood=o.get("likelihood", 0.0))
    r = qm.reconstruct(mv, inp, k=o.get("k", 64), refine_view=o.get("refine_view", True))
    out = None
    if o.get("out_dir"):
        os.makedirs(o["out_dir"], exist_ok=True)
        out = os.path.join(o["out_dir"], os.path.splitext(os.path.basename(path))[0] + ".csv")
        r.write(out)
    valid = r.valid.astype(bool)
    views = r.views[valid]
    mean = r.mean_view()
    return {"file": path, "frames": int(r.frames), "valid_frames": int(valid.sum()),
            "azimuth": float(mean.azimuth) if mean is not None else math.nan,
            "elevation": float(mean.elevation) if mean is not None else math.nan,
            "scale": float(np.mean(r.scales[valid])) if valid.any() else math.nan,
            "poses": r.poses, "output": out, "seconds": time.perf_counter() - t0,
            "worker_pid": os.getpid(), "view_count": int(len(views))}


_BATCH_FUNCS = {"recognize": recognize_one, "reconstruct": reconstruct_one}


def submit_batch(client, kind: str, db_path: str, files: Sequence[str], retries: int = 3, **options):
    """Submits one task per file ("recognize" or "reconstruct"); returns the futures in file order.

    Each task is retried up to `retries` times when its worker dies. Its key names the file's
    position, so a retry replaces the lost attempt and a file is never counted twice.
    """
    if kind not in _BATCH_FUNCS:
        raise qm.InvalidArgument(f"quadmotion.dask: batch kind must be recognize or reconstruct, found '{kind}'")
    func = _BATCH_FUNCS[kind]
    defaults = (dict(method="lng", set="vel", fps=30.0, k=256, window=10, markerset="") if kind == "recognize"
                else dict(out_dir=None, k=64, fps=30.0, azimuths="0:10:350", elevations="0:10:90"))
    defaults.update(options)
    db_path = os.path.abspath(db_path)
    files = [os.path.abspath(f) for f in files]
    if len(set(files)) != len(files):
        raise qm.InvalidArgument("quadmotion.dask: a file is listed twice in the batch")
    token = f"{time.time_ns():x}"
    return [client.submit(func, db_path, f, defaults, key=f"quadmotion-{kind}-{token}-{i}", retries=retries,
                          pure=False) for i, f in enumerate(files)]


def gather_batch(client, futures, progress: bool = True):
    """Waits for a batch (Dask's progress bar on the terminal when `progress`) and returns its table."""
    if progress:
        from distributed import progress as dask_progress

        dask_progress(futures, notebook=False)
    return batch_table(client.gather(futures))


def batch_table(results: Sequence[dict]):
    """The batch's results as one pandas DataFrame, one row per file, in the batch's order."""
    import pandas as pd

    return pd.DataFrame(list(results))


def recognize_files(client, db_path: str, files: Sequence[str], method: str = "lng", set: str = "vel",
                    fps: float = 30.0, k: int = 256, window: int = 10, markerset: str = "", retries: int = 3,
                    progress: bool = True, **options):
    """Recognition of many files as Dask tasks; one DataFrame row per file.

    3D motion files are recognised as ``quadmotion recognize DB --input FILE`` does (features
    `set` at `fps`, distance gate calibrated on the database); DeepLabCut / 2D CSV tracks as
    ``recognize --input2d`` (the multi-view index; options azimuths, elevations, map, camera,
    likelihood). Columns: file, kind, frames, label (the most frequent), summary (fraction per
    label), labels (per frame), seconds, worker_pid.
    """
    futures = submit_batch(client, "recognize", db_path, files, retries, method=method, set=set, fps=fps, k=k,
                           window=window, markerset=markerset, **options)
    return gather_batch(client, futures, progress)


def reconstruct_files(client, db_path: str, files: Sequence[str], out_dir: str | None = None, k: int = 64,
                      fps: float = 30.0, azimuths: str = "0:10:350", elevations: str = "0:10:90",
                      retries: int = 3, progress: bool = True, **options):
    """Reconstruction of many 2D files as Dask tasks (as ``quadmotion reconstruct --input2d``).

    Every worker builds the database's multi-view index once (a replica: a batch spreads files,
    not the index). Columns: file, frames, valid_frames, azimuth, elevation, scale, poses
    ((frames, markers, 3) array), output (CSV written into out_dir), seconds, worker_pid.
    """
    futures = submit_batch(client, "reconstruct", db_path, files, retries, out_dir=out_dir, k=k, fps=fps,
                           azimuths=azimuths, elevations=elevations, **options)
    return gather_batch(client, futures, progress)
