"""The example scripts of client/python/examples run to completion with small ray counts and
write their figures (non-blank PNGs). The thickness sweep submits its materials to a coordinator
and a worker started here on loopback, as a user with a cluster would run it."""

import os
import subprocess
import sys

import numpy as np
from matplotlib import image

from conftest import SOURCE_DIR, binary
from test_client import Daemon

EXAMPLES = os.path.join(SOURCE_DIR, "client", "python", "examples")


def run_example(name, args, cwd):
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *args], cwd=cwd,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{name}: {r.stdout}\n{r.stderr}"
    return r.stdout


def assert_figure(path, min_colours):
    assert os.path.getsize(path) > 10_000
    pixels = image.imread(path)
    assert pixels.shape[0] > 300 and pixels.shape[1] > 300
    colours = np.unique((pixels[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0)
    assert len(colours) >= min_colours, f"{path}: {len(colours)} colours"


def test_thickness_sweep_through_a_coordinator(tmp_path):
    c = Daemon([binary("gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir",
                str(tmp_path / "data")], str(tmp_path / "coordinator"))
    w = None
    try:
        address = "127.0.0.1:" + c.wait_for_line("listening on ").rsplit(":", 1)[1]
        w = Daemon([binary("gonio-worker"), "--coordinator", address, "--threads", "2"],
                   str(tmp_path / "worker"))
        out = run_example("thickness_sweep.py", ["--coordinator", address, "--rays", "64",
                                                 "--thickness", "150:700:50",
                                                 "-o", "sweep.png"], tmp_path)
    finally:
        if w:
            w.stop()
        c.stop()
    print(out)
    assert "wrote sweep.png" in out
    assert len([l for l in out.splitlines() if " nm  hue " in l]) == 12
    assert_figure(tmp_path / "sweep.png", min_colours=50)


def test_roughness_study(tmp_path):
    out = run_example("roughness_study.py", ["--rays", "4000", "-o", "rough.png"], tmp_path)
    print(out)
    assert "wrote rough.png" in out
    assert_figure(tmp_path / "rough.png", min_colours=50)


def test_plots(paint_db, tmp_path):
    import gonio.plot
    for name, fig in (("polar", gonio.plot.polar(paint_db, 30)),
                      ("spectrum", gonio.plot.spectrum(paint_db, 0))):
        fig.savefig(tmp_path / f"{name}.png", dpi=80)
        assert_figure(tmp_path / f"{name}.png", min_colours=20)


def test_paint_design(tmp_path):
    # Runs and draws at a small size; it does not claim the recovery (tests/design/paint_test.cpp
    # does, at 2000 rays and a grid of 5).
    out = run_example("paint_design.py", ["--rays", "200", "--grid", "3", "--max-local", "4",
                                          "-o", "design.png"], tmp_path)
    print(out)
    assert "wrote design.png" in out
    line = next(l for l in out.splitlines() if l.startswith("recovered "))
    rms = float(line.split(" = ")[1].split()[0])
    assert 1 <= rms <= 6, line
    assert_figure(tmp_path / "design.png", min_colours=20)
