#!/usr/bin/env python3
"""A tour of quadmotion from Python on the Vienna Horse Data Collection (VHDC).

Loads the VHDC files into a database (session M1 as the database, M2 as new recordings),
searches a pose and a motion, recognises the gait of an M2 trial frame by frame with the
online recogniser, reconstructs it from a side view, and plots it all with matplotlib.
Runs as a script or cell by cell in Jupyter (each "# %%" is a cell).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/vhdc_tour.py [VHDC_DIR] [OUT.png]
"""
# %%
import glob
import os
import sys
import tempfile

import matplotlib

if "ipykernel" not in sys.modules:
    matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import quadmotion as qm

here = os.path.dirname(os.path.abspath(__file__))
vhdc = sys.argv[1] if len(sys.argv) > 1 else os.path.join(here, "..", "..", "..", "shared", "data", "horse-vhdc")
out_png = sys.argv[2] if len(sys.argv) > 2 else "vhdc_tour.png"
files = sorted(glob.glob(os.path.join(vhdc, "*_kinematics.csv")))
if not files:
    sys.exit(f"no VHDC files in {vhdc}")

# %% The database: M1 trials, metadata from the file names.
work = tempfile.mkdtemp(prefix="quadmotion-")
db = qm.Database.create(os.path.join(work, "vhdc_m1.qmdb"))
qm.import_files(db, [f for f in files if "_M1_" in f], meta_from_name="{subject}_{session}_{label}{take}_kinematics")
for t in db.trials():
    print(f"{t.id:3d} {t.name:30s} {t.label:5s} {t.frames:5d} frames at {t.fps:g} Hz")

# %% Pose search: the 8 database frames nearest to a frame of a new recording.
query = qm.read_motion([f for f in files if "_M2_trot1" in f][0])
fdb = qm.build_feature_database(db, "pos", fps=30.0)
index = qm.KnnIndex(fdb.values)  # a view of the feature rows: no copy
qf = qm.compute_features(query, "horse-vhdc", "pos", fps=30.0)
rows, dist = index.knn(qf.values[60], 8)
for r, d in zip(rows, dist):
    t = fdb.trials[fdb.row_trial[r]]
    print(f"  {t.name:30s} frame {t.source_frame(fdb.row_frame[r]):5d}  {d:8.1f} mm")

# %% Motion search (LNG): which database segments look like one second of the query?
res = qm.search_motion(fdb, index, qf.values[30:60], k=64, top=5)
for m in res.matches:
    print(f"  {fdb.trials[m.trial_index].name:30s} frames {m.start}-{m.end}  cost {m.cost:.1f} mm")

# %% Online recognition: push one feature frame at a time (velocity features at 30 Hz).
vdb = qm.build_feature_database(db, "vel", fps=30.0)
vindex = qm.KnnIndex(vdb.values)
rec = qm.Recognizer(vdb, vindex)
vq = qm.compute_features(query, "horse-vhdc", "vel", fps=30.0)
frames = [rec.push(row) for row in vq.values]
labels = [f["label"] for f in frames]
votes = np.array([[f["votes"][c] for c in rec.classes] for f in frames])
print("recognised:", {c: labels.count(c) for c in set(labels)})

# %% Reconstruction from 2D: the query seen from its left side, as an orthographic camera would.
mv = qm.MultiViewIndex.build(db, "0:20:340", "0:20:80")
points = qm.normalised_points(query, "horse-vhdc")[::4]  # 120 Hz -> 30 Hz
f2d = qm.project_f2d10(points, qm.View(90, 0)).reshape(-1, 5, 2)
recon = qm.reconstruct(mv, qm.Input2D(f2d, 30.0))
hooves = [recon.markers.index(m) for m in ("HFL", "HHL")]

# %% Plot: votes per frame, and the reconstructed fore/hind left hoof heights.
fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=False)
for i, c in enumerate(rec.classes):
    ax[0].plot(votes[:, i], label=f"{c} votes")
ax[0].set_xlabel("frame (30 Hz)")
ax[0].set_ylabel("LNG votes")
ax[0].set_title(f"{query.meta.name}: recognised as {max(set(labels), key=labels.count)}")
ax[0].legend()
t = np.arange(recon.frames) / recon.fps
for j, name in zip(hooves, ("fore left hoof", "hind left hoof")):
    ax[1].plot(t, recon.poses[:, j, 2], label=f"{name} (reconstructed)")
    true = points[:, 1 if name.startswith("fore") else 3, 2]
    ax[1].plot(t, true, "--", label=f"{name} (measured)")
ax[1].set_xlabel("time (s)")
ax[1].set_ylabel("height relative to the withers (mm)")
ax[1].legend(fontsize=8)
fig.tight_layout()
fig.savefig(out_png, dpi=100)
print("wrote", out_png)
