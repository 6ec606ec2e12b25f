"""Shared fixtures of the Python suite: the CLI binary (answers are compared with it), the
shared real data (tests that need it skip with a message when it is absent) and databases
made by the CLI, so that the module reads what the command line wrote."""
import glob
import json
import os
import subprocess

import pytest

import quadmotion as qm

VHDC_TEMPLATE = "{subject}_{session}_{label}{take}_kinematics"


def cli_path():
    p = os.environ.get("QUADMOTION_CLI")
    if not p or not os.path.exists(p):
        pytest.fail("QUADMOTION_CLI is not set to the quadmotion binary (run through ctest)")
    return p


def shared_data():
    return os.environ.get("QUADMOTION_SHARED_DATA",
                          os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared", "data"))


def run_cli(*args, json_out=True):
    """Runs the CLI; returns its parsed JSON (or stdout)."""
    r = subprocess.run([cli_path(), *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"quadmotion {' '.join(map(str, args))} failed: {r.stderr.strip()}")
    return json.loads(r.stdout) if json_out else r.stdout


@pytest.fixture(scope="session")
def vhdc_files():
    files = sorted(glob.glob(os.path.join(shared_data(), "horse-vhdc", "*_kinematics.csv")))
    if not files:
        pytest.skip(f"shared data not found: {shared_data()}/horse-vhdc")
    return files


@pytest.fixture(scope="session")
def vhdc_db(tmp_path_factory, vhdc_files):
    """Both VHDC sessions, imported by the CLI."""
    path = tmp_path_factory.mktemp("db") / "vhdc.qmdb"
    run_cli("db", "create", path, json_out=False)
    run_cli("db", "import", path, *vhdc_files, "--meta-from-name", VHDC_TEMPLATE, json_out=False)
    return str(path)


@pytest.fixture(scope="session")
def vhdc_m1_db(tmp_path_factory, vhdc_files):
    """Session M1 only (the queries of M2 are then new recordings)."""
    path = tmp_path_factory.mktemp("db") / "vhdc_m1.qmdb"
    run_cli("db", "create", path, json_out=False)
    run_cli("db", "import", path, *[f for f in vhdc_files if "_M1_" in f], "--meta-from-name", VHDC_TEMPLATE,
            json_out=False)
    return str(path)


@pytest.fixture(scope="session")
def synth_db(tmp_path_factory):
    """A small synthetic database (needs no shared data): 2 horses, walk and trot."""
    path = tmp_path_factory.mktemp("db") / "synth.qmdb"
    qm.synth_database(str(path), horses=2, trials=2, seconds=4.0, fps=60.0, markerset="horse-vhdc")
    return str(path)
