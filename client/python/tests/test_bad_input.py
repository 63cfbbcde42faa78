"""Bad input raises Python exceptions that say what is wrong; nothing crashes the interpreter.
Each case runs in the test process itself, so a crash would fail the whole file."""

import numpy as np
import pytest

import gonio


def test_malformed_material_names_the_line():
    text = 'name: "x"\nlayers {\n  index: 2.3\n  thickness_um: oops\n}\n'
    with pytest.raises(ValueError, match=r"^<text>:4:\d+: ") as e:
        gonio.Material.from_text(text)
    assert "Expected double, got: oops" in str(e.value)
    with pytest.raises(ValueError, match=r"^mine\.textproto:2:\d+: "):
        gonio.Material.from_text('name: "x"\nlayers { index: }\n', source="mine.textproto")
    # A well-formed text with a bad value names the field.
    with pytest.raises(ValueError, match=r"layers\[0\]"):
        gonio.Material.from_text('name: "x"\nlayers { index: 2.3 thickness_um: -1 }\n')


def test_client_options():
    with pytest.raises(gonio.NotFoundError, match="no-such-ca.pem"):
        gonio.Client("127.0.0.1:1", tls_ca="no-such-ca.pem")
    with pytest.raises(ValueError, match="token"):
        gonio.Client("127.0.0.1:1", token="")

    def boom(status):
        raise RuntimeError("stop")
    # An exception in the progress callback reaches the caller once the run is over.
    with pytest.raises(RuntimeError, match="stop"):
        gonio.run("thin-film-310.5", rays=16, progress=boom)


def test_unreachable_coordinator_is_unavailable():
    client = gonio.Client("127.0.0.1:1")
    with pytest.raises(gonio.RpcError) as e:
        client.status("no-such-job")
    assert e.value.code == "UNAVAILABLE"


def test_unknown_job_on_a_coordinator(tmp_path):
    from test_client import Daemon
    from conftest import binary
    c = Daemon([binary("gonio-coordinator"), "--listen", "127.0.0.1:0",
                "--data-dir", str(tmp_path / "data")], str(tmp_path / "coordinator"))
    try:
        address = "127.0.0.1:" + c.wait_for_line("listening on ").rsplit(":", 1)[1]
        client = gonio.Client(address)
        for call in (client.status, client.cancel, lambda j: list(client.watch(j)),
                     lambda j: client.download(j, str(tmp_path / "x.db"))):
            with pytest.raises(gonio.RpcError) as e:
                call("no-such-job")
            assert e.value.code == "NOT_FOUND", e.value
            assert "no-such-job" in e.value.message
        assert not (tmp_path / "x.db").exists()
        with pytest.raises(ValueError, match="plan.rays"):
            client.submit("glass-pane", rays=0)
    finally:
        c.stop()


def test_wrong_shaped_arrays(paint_db):
    good = np.array([[30.0, 0.0]])
    for bad in (np.zeros((4, 4)), np.zeros((2, 2, 2)), np.zeros(5), [[1, 2, 3, 4]], "abc",
                np.zeros((0, 1))):
        with pytest.raises(ValueError, match="shape|array"):
            paint_db.eval(bad, good)
        with pytest.raises(ValueError, match="shape|array"):
            paint_db.eval(good, bad)
        with pytest.raises(ValueError, match="shape|array"):
            paint_db.pdf(bad, good)
    with pytest.raises(ValueError, match="3 and 2"):
        paint_db.eval(np.zeros((3, 2)) + 30, np.zeros((2, 2)))
    with pytest.raises(ValueError, match="u"):
        paint_db.sample(good, np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"u must be in \[0, 1\)"):
        paint_db.sample(good, np.ones((1, 3)))
    # Values outside the sampled range or not directions name the pair.
    with pytest.raises(ValueError, match=r"pair\[1\].*theta"):
        paint_db.eval(np.array([[30.0, 0], [80.0, 0]]), np.array([10.0, 0]))
    with pytest.raises(ValueError, match=r"pair\[0\]: not a unit vector"):
        paint_db.eval(np.array([0.0, 0, 2]), np.array([0.0, 0, 1]))
    with pytest.raises(ValueError, match=r"theta must be in \[0, 180\]"):
        paint_db.eval(good, np.array([[200.0, 0]]))
    with pytest.raises(ValueError, match="finite"):
        paint_db.eval(np.array([[np.nan, 0]]), good)
    with pytest.raises(ValueError):
        paint_db.albedo(85)
    with pytest.raises(ValueError):
        gonio.colour.srgb(np.zeros((2, 0)))
    assert paint_db.eval(good, good).shape == (1, paint_db.bins)  # still usable


def test_bad_files_and_plans(tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database")
    with pytest.raises((ValueError, gonio.Error)):
        gonio.open(junk)
    with pytest.raises((ValueError, gonio.Error), match="missing.db"):
        gonio.open(tmp_path / "missing.db")
    with pytest.raises(ValueError, match="plan.rays"):
        gonio.run("glass-pane", rays=0)
    with pytest.raises(ValueError, match="plan.theta_deg"):
        gonio.run("glass-pane", theta=[95])
    with pytest.raises(TypeError):
        gonio.run(42)
    with pytest.raises(gonio.NotFoundError, match="unknown material"):
        gonio.run("no-such-material")
