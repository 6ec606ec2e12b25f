"""The .pyi stubs describe the module that was built: every public name is in them, and they
are what scripts/gen_python_stubs.py writes now (regenerate after changing the bindings)."""
import ast
import os
import subprocess
import sys

import quadmotion
import quadmotion._quadmotion as ext

SRC = os.environ.get("QUADMOTION_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
STUB = os.path.join(SRC, "python", "quadmotion", "_quadmotion.pyi")


def test_every_public_name_is_in_the_stub():
    with open(STUB) as f:
        tree = ast.parse(f.read())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    public = {n for n in dir(ext) if not n.startswith("_")}
    assert public - stubbed == set()


def test_stub_is_up_to_date(tmp_path):
    out = tmp_path / "stub.pyi"
    subprocess.run([sys.executable, os.path.join(SRC, "scripts", "gen_python_stubs.py"), str(out)], check=True)
    with open(STUB) as f, open(out) as g:
        assert f.read() == g.read(), "run scripts/gen_python_stubs.py to regenerate the stub"


def test_docstrings_everywhere():
    for n in ("read_motion", "KnnIndex", "Recognizer", "reconstruct", "track_video", "MultiViewIndex"):
        assert (getattr(quadmotion, n).__doc__ or "").strip(), n
    import quadmotion.dask as qd
    for n in qd.__all__:
        assert (getattr(qd, n).__doc__ or "").strip(), n
