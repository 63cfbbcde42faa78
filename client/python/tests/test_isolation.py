"""Issue 27, isolation through the Python client: against a coordinator with tokens on loopback,
bob cannot see, list, watch or download alice's job; the admin can."""

import pytest

import gonio
from conftest import binary
from test_client import Daemon

ALICE = "alice-token-0123456789abcdef"
BOB = "bob-token-0123456789abcdef"
ROOT = "root-token-0123456789abcdef"


@pytest.fixture
def secured(tmp_path):
    tokens = tmp_path / "tokens"
    tokens.write_text(f"{ALICE} client alice\n{BOB} client bob\n{ROOT} admin root\n")
    tokens.chmod(0o600)
    c = Daemon([binary("gonio-coordinator"), "--listen", "127.0.0.1:0",
                "--data-dir", str(tmp_path / "data"), "--tokens", str(tokens)],
               str(tmp_path / "coordinator"))
    try:
        c.address = "127.0.0.1:" + c.wait_for_line("listening on ").rsplit(":", 1)[1]
        yield c
    finally:
        c.stop()


def test_bob_cannot_see_alices_job(secured, tmp_path):
    alice = gonio.Client(secured.address, token=ALICE)
    bob = gonio.Client(secured.address, token=BOB)
    root = gonio.Client(secured.address, token=ROOT)
    job = alice.submit("glass-pane", theta=0, rays=100)
    mine = bob.submit("glass-pane", theta=0, rays=100)

    with pytest.raises(gonio.RpcError) as e:
        bob.status(job)
    assert e.value.code == "PERMISSION_DENIED"
    assert f"bob may not see job {job} of alice" in e.value.message
    print("bob: status:", e.value.message)
    assert [j["job_id"] for j in bob.list()] == [mine]
    with pytest.raises(gonio.RpcError) as e:
        next(iter(bob.watch(job)))
    assert e.value.code == "PERMISSION_DENIED"
    with pytest.raises(gonio.RpcError) as e:
        bob.download(job, str(tmp_path / "stolen.db"))
    assert e.value.code == "PERMISSION_DENIED"
    assert not (tmp_path / "stolen.db").exists()

    assert alice.status(job)["state"] == "QUEUED"
    assert root.status(job)["owner"] == "alice"
    assert sorted(j["job_id"] for j in root.list()) == sorted([job, mine])
    assert next(iter(root.watch(job)))["state"] == "QUEUED"
