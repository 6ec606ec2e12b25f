"""Video tracking from Python equals `quadmotion track` on the same rendered video."""
import json
import os

import numpy as np

import quadmotion as qm
from conftest import run_cli


def test_track_video_equals_cli(tmp_path):
    video = tmp_path / "walk.avi"
    run_cli("track", "--render", video, "--seconds", 1.5, "--json")
    keys = tmp_path / "walk.keyframes.json"
    out = tmp_path / "cli.csv"
    cli = run_cli("track", video, "--keyframes", keys, "-o", out, "--json")
    res = qm.track_video(str(video), keyframes=str(keys))
    ref = qm.read_track2d(str(out))
    assert res.roles.points == ref.points
    np.testing.assert_allclose(res.roles.xy, ref.xy, atol=2e-3, equal_nan=True)
    s = res.summary
    assert s["frames"] == cli["frames"] and s["tracks"] == cli["tracks"]
    # Key frames as a list of dicts give the same answer.
    with open(keys) as f:
        again = qm.track_video(str(video), keyframes=json.load(f))
    np.testing.assert_array_equal(again.roles.xy, res.roles.xy)


def test_render_and_score(tmp_path):
    truth = qm.render_synthetic_video(str(tmp_path / "t.avi"), seconds=1.0)
    assert truth["frames"] == 30 and truth["truth_roles"].num_frames == 30
    res = qm.track_video(str(tmp_path / "t.avi"), keyframes=truth["keyframes"])
    score = qm.score_tracks(res.roles, truth["truth_roles"], 2.0)
    assert score["head"] > 0.9 and score["root"] > 0.9
