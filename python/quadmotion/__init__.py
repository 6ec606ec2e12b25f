"""quadmotion: retrieval, recognition and reconstruction of quadruped motions.

The Python front end of the C++ library (see docs/python.md). Arrays are numpy, float32,
millimetres, Z up, NaN for a missing sample; a motion's positions, feature matrices and kNN
answers are views of the library's own buffers (no copy). Long calls release the GIL. Errors
are ``quadmotion.Error`` and its subclasses, with the library's one-line message.

    >>> import quadmotion as qm
    >>> db = qm.Database.open("vhdc.qmdb", read_only=True)
    >>> fdb = qm.build_feature_database(db, "pos")
    >>> index = qm.KnnIndex(fdb.values)
    >>> rows, distances = index.knn(fdb.values[0], 16)

``quadmotion.dlc`` reads DeepLabCut files into DeepLabCut's pandas layout;
``quadmotion.dask`` shards the indexes over Dask workers and runs batches of files.
"""
from ._quadmotion import *  # noqa: F401,F403
from ._quadmotion import __doc__ as _ext_doc  # noqa: F401
from . import _quadmotion as _ext

from .dlc import read_dlc_dataframe  # noqa: F401

__all__ = [n for n in dir(_ext) if not n.startswith("_")] + ["read_dlc_dataframe"]
__version__ = "0.1.0"
