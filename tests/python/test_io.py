"""Readers: every format the CLI reads, zero-copy views, errors as exceptions with the
library's message, DeepLabCut into pandas in DeepLabCut's layout."""
import glob
import os

import numpy as np
import pytest

import quadmotion as qm
from conftest import run_cli, shared_data


def test_motion_from_array_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(20, 3, 3)).astype(np.float32) * 100
    pos[3, 1] = np.nan
    m = qm.Motion(pos, ["A", "B", "C"], 100.0, name="t", label="walk")
    assert m.num_frames == 20 and m.markers == ["A", "B", "C"] and m.meta.label == "walk"
    np.testing.assert_array_equal(m.positions, pos)
    for ext in ("csv", "trc", "c3d"):
        p = str(tmp_path / f"t.{ext}")
        qm.write_motion(m, p)
        back = qm.read_motion(p)
        assert back.num_frames == 20 and back.fps == pytest.approx(100.0)
        np.testing.assert_allclose(back.positions, pos, atol=1e-3, equal_nan=True)


def test_positions_is_a_view_without_copy():
    m = qm.Motion(np.zeros((4, 2, 3), np.float32), ["A", "B"], 30.0)
    p = m.positions
    assert p.dtype == np.float32 and p.shape == (4, 2, 3) and p.flags["C_CONTIGUOUS"]
    assert not p.flags["OWNDATA"]
    p[1, 1, 2] = 7.5
    # A second view sees the write: both look at the C++ buffer.
    assert m.positions[1, 1, 2] == 7.5
    del m
    assert p[1, 1, 2] == 7.5  # the view keeps the motion alive


def test_error_is_the_library_one_line_message(tmp_path):
    bad = tmp_path / "bad.trc"
    bad.write_text("not a trc file\n")
    with pytest.raises(qm.FormatError) as e:
        qm.read_motion(str(bad))
    msg = str(e.value)
    assert msg.startswith("quadmotion: ") and "bad.trc" in msg and "\n" not in msg
    # The CLI prints the same line.
    import subprocess
    from conftest import cli_path
    r = subprocess.run([cli_path(), "info", str(bad)], capture_output=True, text=True)
    assert r.returncode != 0 and msg in r.stderr
    with pytest.raises(qm.InvalidArgument):
        qm.read_motion(str(bad), format="nonsense")
    assert issubclass(qm.InvalidArgument, ValueError) and issubclass(qm.FormatError, qm.Error)


def test_float64_is_refused_with_a_clear_message():
    with pytest.raises(qm.InvalidArgument, match="float32"):
        qm.KnnIndex(np.zeros((4, 3)))


def test_every_format_the_cli_reads(vhdc_files):
    data = shared_data()
    cases = [vhdc_files[0]]
    cases += sorted(glob.glob(os.path.join(data, "dog-mann", "joints", "*.txt")))[:1]
    cases += sorted(glob.glob(os.path.join(data, "dog-mann", "bvh", "*.bvh")))[:1]
    cases += sorted(glob.glob(os.path.join(data, "human-cmu-bvh", "*.bvh")))[:1]
    cases += [os.path.join(data, "c3d", "c3d-org", "sample_01", f)
              for f in ("Eb015pi.c3d", "Eb015pr.c3d")
              if os.path.exists(os.path.join(data, "c3d", "c3d-org", "sample_01", f))]
    cases = [c for c in cases if os.path.exists(c) and not c.endswith("dog_clips_info.txt")]
    assert len(cases) >= 3
    for path in cases:
        m = qm.read_motion(path)
        info = run_cli("info", path, "--json")
        assert m.num_frames == info["frames"], path
        assert m.markers == info["markers"], path
        assert m.fps == pytest.approx(info["fps"]), path
        assert m.positions.shape == (m.num_frames, m.num_markers, 3)


def test_dlc_labelled_file_as_deeplabcut_dataframe():
    pd = pytest.importorskip("pandas")
    path = os.path.join(shared_data(), "horse-dlc", "CollectedData_lyphardcross.csv")
    if not os.path.exists(path):
        pytest.skip(f"shared data not found: {path}")
    df = qm.read_dlc_dataframe(path)
    ref = pd.read_csv(path, header=[0, 1, 2], index_col=[0, 1, 2])
    assert list(df.columns.names) == ["scorer", "bodyparts", "coords"]
    assert list(df.columns) == list(ref.columns)
    assert list(df.index) == list(ref.index)
    np.testing.assert_allclose(df.to_numpy(), ref.to_numpy(dtype=float), rtol=0, atol=1e-3, equal_nan=True)
    t = qm.read_track2d(path)
    assert t.xy.shape == (len(ref), 16, 2) and t.likelihood is None
    info = run_cli("info", path, "--json")
    assert t.points == info["points"] and t.num_frames == info["frames"]


def test_dlc_prediction_round_trip_as_dataframe(tmp_path):
    pd = pytest.importorskip("pandas")
    xy = np.arange(5 * 2 * 2, dtype=np.float32).reshape(5, 2, 2)
    lk = np.linspace(0.1, 1.0, 10, dtype=np.float32).reshape(5, 2)
    xy[2, 1] = np.nan
    t = qm.Track2D(xy, ["nose", "withers"], 15.0, likelihood=lk)
    p = str(tmp_path / "pred.csv")
    qm.write_dlc_csv(t, p)
    df = qm.read_dlc_dataframe(p)
    ref = pd.read_csv(p, header=[0, 1, 2], index_col=0)
    assert list(df.columns) == list(ref.columns)
    assert [c[2] for c in df.columns] == ["x", "y", "likelihood"] * 2
    np.testing.assert_allclose(df.to_numpy(), ref.to_numpy(dtype=float), atol=1e-5, equal_nan=True)
    # A threshold hides low-likelihood predictions, as read_track2d does.
    low = qm.read_dlc_dataframe(p, likelihood_threshold=0.5)
    assert np.isnan(low.iloc[0, 0]) and not np.isnan(low.iloc[4, 0])
