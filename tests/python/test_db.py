"""The database from Python: create, import, list, trial data, annotations; the same trials
and numbers as the CLI's `db list` / `db export`."""
import numpy as np
import pytest

import quadmotion as qm
from conftest import VHDC_TEMPLATE, run_cli


def test_create_import_list_and_load(tmp_path, vhdc_files, vhdc_db):
    path = str(tmp_path / "py.qmdb")
    db = qm.Database.create(path)
    summaries = qm.import_files(db, vhdc_files, meta_from_name=VHDC_TEMPLATE)
    assert [s["file"] for s in summaries] == vhdc_files
    trials = db.trials()
    cli = run_cli("db", "list", vhdc_db, "--json")
    assert [(t.name, t.subject, t.session, t.label, t.take, t.frames) for t in trials] == \
        [(c["name"], c["subject"], c["session"], c["label"], c["take"], c["frames"]) for c in cli]
    # Trial data equals the file as the CLI's database holds it.
    cli_db = qm.Database.open(vhdc_db, read_only=True)
    for t in trials[:3]:
        a = db.load(t.id)
        b = cli_db.load(cli_db.find_trial(t.name).id)
        np.testing.assert_array_equal(a.positions, b.positions)
        assert a.fps == b.fps and a.markers == b.markers
    src = qm.read_motion(vhdc_files[0])
    np.testing.assert_array_equal(db.load(trials[0].id).positions, src.positions)


def test_import_failure_leaves_the_database_as_it_was(tmp_path, vhdc_files):
    path = str(tmp_path / "atomic.qmdb")
    db = qm.Database.create(path)
    bad = tmp_path / "broken.csv"
    bad.write_text('"Frame","Time",HeadX\n1,0.0,abc\n')
    with pytest.raises(qm.Error) as e:
        qm.import_files(db, [vhdc_files[0], str(bad)])
    assert "broken.csv" in str(e.value)
    assert db.trials() == []


def test_annotations_and_meta(tmp_path, synth_db):
    db = qm.Database.open(synth_db)
    t = db.trials()[0]
    cycles = db.annotations(t.id, "cycle")
    assert cycles and all(a.kind == "cycle" and a.first <= a.last for a in cycles)
    db.add_annotations([qm.Annotation(t.id, 3, 9, "class", "walk", source="py")])
    mine = [a for a in db.annotations(t.id, "class") if a.source == "py"]
    assert [(a.first, a.last, a.label) for a in mine] == [(3, 9, "walk")]
    db.remove_annotations(t.id, "class", "py")
    assert not [a for a in db.annotations(t.id, "class") if a.source == "py"]
    db.set_meta("python.test", "1")
    assert db.meta("python.test") == "1" and db.meta("absent") is None
    assert db.find_trial("no such trial") is None
    with pytest.raises(qm.DatabaseError):
        qm.Database.open(str(tmp_path / "missing.qmdb"))


def test_add_trial_from_array(tmp_path):
    db = qm.Database.create(str(tmp_path / "a.qmdb"))
    m = qm.synth_trial(gait="trot", seconds=2.0, fps=60.0, markerset="horse-vhdc")
    m.meta.name = "array trial"
    tid = db.add_trial(m, "horse-vhdc")
    back = db.load(tid)
    np.testing.assert_array_equal(back.positions, m.positions)
    assert db.trial(tid).name == "array trial" and db.total_frames() == m.num_frames
