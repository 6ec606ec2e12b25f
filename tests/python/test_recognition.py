"""Recognition from Python equals the CLI's: offline labels, the online recogniser fed
frame by frame (and through StreamFeatures, as `recognize --stream`), the evaluation."""
import json
import os
import subprocess

import numpy as np
import pytest

import quadmotion as qm
from conftest import cli_path, run_cli


def _cli_labels(out):
    return [f["label"] for f in out["frames"]]


@pytest.mark.parametrize("method", ["lng", "knn"])
def test_file_labels_equal_cli(vhdc_m1_db, vhdc_files, method):
    query = [f for f in vhdc_files if "_M2_trot1" in f][0]
    cli = run_cli("recognize", vhdc_m1_db, "--input", query, "--method", method, "--json")
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    fdb = qm.build_feature_database(db, "vel", 30.0)
    index = qm.KnnIndex(fdb.values)
    motion = qm.read_motion(query)
    q = qm.compute_features(motion, "horse-vhdc", "vel", 30.0)
    res = qm.recognize(fdb, index, q, session=motion.meta.session, subject=motion.meta.subject)
    assert res.classes == cli["classes"]
    assert res.labels(method) == _cli_labels(cli)
    votes = res.votes(method)
    assert [dict(zip(res.classes, map(int, v))) for v in votes] == \
        [{c: f["votes"].get(c, 0) for c in res.classes} for f in cli["frames"]]
    assert res.to_json(method)["frames"] == cli["frames"]
    # A correct answer on this data: trot is trot for most frames.
    assert res.summary(method).get("trot", 0) > 0.5


def test_database_trial_with_gate_equals_cli(vhdc_db):
    trial = "Horse1_M2_walk3_kinematics"
    cli = run_cli("recognize", vhdc_db, "--input", trial, "--json")
    db = qm.Database.open(vhdc_db, read_only=True)
    fdb = qm.build_feature_database(db, "vel", 30.0)
    index = qm.KnnIndex(fdb.values)
    ti = fdb.find_trial(trial)
    info = db.find_trial(trial)
    q = qm.compute_features(db.load(info.id), info.markerset, "vel", 30.0)
    res = qm.recognize(fdb, index, q, exclude="same-trial", query_trial_index=ti)
    assert res.labels("lng") == _cli_labels(cli)


def test_online_recogniser_equals_offline(vhdc_m1_db, vhdc_files):
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    fdb = qm.build_feature_database(db, "vel", 30.0)
    index = qm.KnnIndex(fdb.values)
    motion = qm.read_motion([f for f in vhdc_files if "_M2_walk1" in f][0])
    q = qm.compute_features(motion, "horse-vhdc", "vel", 30.0)
    offline = qm.recognize(fdb, index, q, gate_quantile=0)
    rec = qm.Recognizer(fdb, index, gate_quantile=0)
    online = [rec.push(row)["label"] for row in q.values]
    assert online == offline.labels("lng")
    assert rec.frames == q.frames
    r = rec.push(q.values[0])
    assert set(r["votes"]) == set(rec.classes) and r["paths"] >= 0


def test_stream_equals_cli_stream(vhdc_m1_db, vhdc_files):
    path = [f for f in vhdc_files if "_M2_trot3" in f][0]
    with open(path) as f:
        text = f.read()
    r = subprocess.run([cli_path(), "recognize", vhdc_m1_db, "--stream", "--stream-fps", "120"], input=text,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    cli = [json.loads(line) for line in r.stdout.splitlines()]
    db = qm.Database.open(vhdc_m1_db, read_only=True)
    fdb = qm.build_feature_database(db, "vel", 30.0)
    index = qm.KnnIndex(fdb.values)
    stream = qm.StreamFeatures("horse-vhdc", "vel", 120.0, 30.0)
    rec = qm.Recognizer(fdb, index)
    motion = qm.read_motion(path)
    cols = [motion.marker_index(n) for n in stream.marker_names]
    labels, last = [], "unknown"
    for frame in motion.positions[:, cols, :]:
        for feature in stream.add(frame.reshape(-1)):
            last = rec.push(feature)["label"]
        labels.append(last)
    assert labels == [c["label"] for c in cli]


def test_evaluation_returns_the_cli_json(vhdc_db, tmp_path):
    out = tmp_path / "eval"
    run_cli("eval", "recognition", vhdc_db, "--split", "session", "--out", out, "--threads", 1, json_out=False)
    with open(out / "recognition.json") as f:
        cli = json.load(f)
    db = qm.Database.open(vhdc_db, read_only=True)
    d = qm.evaluate_recognition(db, exclude="same-session", threads=1)
    for key in ("split", "classes", "database_rows", "query_trials", "query_frames"):
        assert d[key] == cli[key], key
    assert d["methods"] == cli["methods"]
