"""DeepLabCut files as the pandas DataFrame layout DeepLabCut itself uses.

DeepLabCut keeps its labels and predictions as a DataFrame with a three-level column
MultiIndex (scorer, bodyparts, coords) and either one row per frame (predictions: a frame
number index; coords x, y, likelihood) or one row per labelled image (labelled data: a
three-level row index labeled-data / video / image; coords x, y). The numbers come from the
library's reader (quadmotion.read_track2d, which validates the file and names the place of
any error); the scorer and the row index are the file's own.
"""
from __future__ import annotations

import csv
from typing import Any

import numpy as np

from . import _quadmotion as _ext


def _header(path: str) -> tuple[list[list[str]], int]:
    """The header rows up to 'coords' and the number of leading index columns."""
    rows: list[list[str]] = []
    with open(path, newline="") as f:
        for row in csv.reader(f):
            rows.append(row)
            if row and row[0] == "coords":
                break
    if not rows or rows[0][:1] != ["scorer"] or rows[-1][:1] != ["coords"]:
        raise _ext.FormatError(f"quadmotion: {path}: line 1: expected DeepLabCut header rows "
                               "'scorer', 'bodyparts', 'coords'")
    coords = rows[-1]
    first = next(i for i in range(1, len(coords)) if coords[i] in ("x", "y", "likelihood"))
    return rows, first


def read_dlc_dataframe(path: str, likelihood_threshold: float = 0.0) -> Any:
    """Reads a DeepLabCut CSV into DeepLabCut's DataFrame layout (needs pandas).

    Columns: MultiIndex (scorer, bodyparts, coords) (plus individuals for multi-animal files);
    rows: the frame index of a prediction file, or (labeled-data, video, image) for labelled
    data. Missing samples are NaN. Predictions below `likelihood_threshold` become NaN in x and
    y (their likelihood is kept), as read_track2d does.
    """
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - pandas is a Debian package of the project
        raise ImportError("quadmotion.read_dlc_dataframe needs pandas (apt-get install python3-pandas)") from e
    track = _ext.read_track2d(path, format="dlc", likelihood_threshold=likelihood_threshold)
    rows, first = _header(path)
    levels = [r[0] for r in rows]
    columns = [tuple(r[c] for r in rows) for c in range(first, len(rows[-1]))]
    coords = rows[-1][first:]
    has_likelihood = "likelihood" in coords
    per_point = 3 if has_likelihood else 2
    n = track.num_frames
    values = np.full((n, len(columns)), np.nan, dtype=np.float64)
    xy = track.xy
    for p in range(track.num_points):
        values[:, p * per_point] = xy[:, p, 0]
        values[:, p * per_point + 1] = xy[:, p, 1]
        if has_likelihood:
            values[:, p * per_point + 2] = track.likelihood[:, p]
    index_rows = []
    with open(path, newline="") as f:
        for i, row in enumerate(csv.reader(f)):
            if i < len(rows) or not any(cell.strip() for cell in row):
                continue
            index_rows.append(tuple(row[:first]))
    if len(index_rows) != n:
        raise _ext.FormatError(f"quadmotion: {path}: expected {n} data rows, found {len(index_rows)}")
    if first == 1:
        index = pd.Index([int(r[0]) if r[0].lstrip("-").isdigit() else r[0] for r in index_rows])
    else:
        index = pd.MultiIndex.from_tuples(index_rows)
    cols = pd.MultiIndex.from_tuples(columns, names=levels)
    return pd.DataFrame(values, index=index, columns=cols)
