"""Shared fixtures of the gonio Python tests, run by ctest as `/usr/bin/python3 -m pytest` with
PYTHONPATH at the build tree's module folder and GONIO_BIN_DIR at its binaries
(client/python/CMakeLists.txt)."""

import json
import os
import subprocess

import pytest

import gonio

BIN_DIR = os.environ.get("GONIO_BIN_DIR", "")
SOURCE_DIR = os.environ.get("GONIO_SOURCE_DIR",
                            os.path.dirname(os.path.dirname(os.path.dirname(
                                os.path.dirname(os.path.abspath(__file__))))))


def binary(name):
    path = os.path.join(BIN_DIR, name)
    if not os.path.exists(path):
        pytest.fail(f"{path} is not built (GONIO_BIN_DIR={BIN_DIR!r})")
    return path


def gonio_cli(*args, cwd=None):
    """Runs the gonio CLI; returns the CompletedProcess (text)."""
    return subprocess.run([binary("gonio"), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def gonio_json(*args, cwd=None):
    r = gonio_cli(*args, "--json", cwd=cwd)
    assert r.returncode == 0, f"gonio {' '.join(map(str, args))}: {r.stderr}"
    return json.loads(r.stdout)


@pytest.fixture(scope="session")
def paint_db(tmp_path_factory):
    """A small rough paint database (spectral, diffuse and glossy) at three incident angles."""
    path = tmp_path_factory.mktemp("paint") / "paint.db"
    gonio.run("paint-rough-3", theta=[0, 30, 60], rays=2000, out=path)
    return gonio.open(path)
