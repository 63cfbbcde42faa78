"""gonio.Client against a coordinator and a worker that this test starts on loopback: submit,
watch to SUCCEEDED, download; the database equals the embedded gonio.run of the same material and
plan byte for byte. Also status, list, cancel, and the token option against today's coordinator."""

import os
import signal
import subprocess
import time

import pytest

import gonio
from conftest import binary


class Daemon:
    """A background process in its own process group, its output in files; stop() always ends
    and reaps it (the fixtures call it on failure too)."""

    def __init__(self, argv, log_prefix):
        self.out_path, self.err_path = log_prefix + ".out", log_prefix + ".err"
        with open(self.out_path, "w") as out, open(self.err_path, "w") as err:
            self.proc = subprocess.Popen(argv, stdout=out, stderr=err, start_new_session=True)

    def wait_for_line(self, prefix, timeout=30):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with open(self.out_path) as f:
                for line in f:
                    if line.startswith(prefix) and line.endswith("\n"):
                        return line[len(prefix):].strip()
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        raise RuntimeError(f"no line '{prefix}'; stderr:\n{open(self.err_path).read()}")

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


@pytest.fixture
def coordinator(tmp_path):
    c = Daemon([binary("gonio-coordinator"), "--listen", "127.0.0.1:0",
                "--data-dir", str(tmp_path / "data")], str(tmp_path / "coordinator"))
    try:
        where = c.wait_for_line("listening on ")
        # Port 0 was asked for: the line holds the real one.
        c.address = "127.0.0.1:" + where.rsplit(":", 1)[1]
        yield c
    finally:
        c.stop()


@pytest.fixture
def worker(coordinator, tmp_path):
    w = Daemon([binary("gonio-worker"), "--coordinator", coordinator.address, "--threads", "1",
                "--name", "py"], str(tmp_path / "worker"))
    try:
        yield w
    finally:
        w.stop()


PLAN = dict(theta=[0, 30], rays=500)


def test_submit_watch_download_equals_embedded_run(coordinator, worker, tmp_path):
    client = gonio.Client(coordinator.address)
    job = client.submit("thin-film-310.5", **PLAN)
    assert job
    updates = list(client.watch(job))
    states = [u["state"] for u in updates]
    assert states[-1] == "SUCCEEDED", (updates, open(worker.err_path).read())
    assert set(states) <= {"QUEUED", "RUNNING", "SUCCEEDED"}
    assert updates[-1]["tasks_done"] == updates[-1]["tasks_total"] == 2
    status = client.status(job)
    assert status["state"] == "SUCCEEDED" and status["material"] == "thin-film-310.5"
    assert [j["job_id"] for j in client.list()] == [job]

    got = client.download(job, str(tmp_path / "d.db"))
    gonio.run("thin-film-310.5", out=tmp_path / "e.db", **PLAN)
    distributed = (tmp_path / "d.db").read_bytes()
    embedded = (tmp_path / "e.db").read_bytes()
    assert got["bytes"] == len(distributed) > 0
    assert distributed == embedded
    db = gonio.open(tmp_path / "d.db")
    assert db.info()["sha256"] == got["sha256"]

    # A watch of a finished job gives its final status and ends.
    assert [u["state"] for u in client.watch(job)][-1] == "SUCCEEDED"


def test_cancel_and_token_against_todays_coordinator(coordinator):
    # No worker: the job stays queued until cancelled. The bearer token is extra metadata that
    # a coordinator without --tokens ignores.
    client = gonio.Client(coordinator.address, token="s3cret")
    job = client.submit(gonio.Material.preset("glass-pane"), theta=0, rays=100)
    assert client.status(job)["state"] == "QUEUED"
    stream = client.watch(job)
    assert next(stream)["state"] == "QUEUED"
    assert client.cancel(job)["state"] == "CANCELLED"
    assert [u["state"] for u in stream][-1] == "CANCELLED"
    with pytest.raises(gonio.RpcError) as e:
        client.download(job, "never.db")
    assert e.value.code == "FAILED_PRECONDITION"
    del stream
    # An abandoned watch is cancelled when dropped, not left hanging.
    job2 = client.submit("glass-pane", theta=0, rays=100)
    s2 = client.watch(job2)
    next(s2)
    del s2
    assert client.status(job2)["state"] == "QUEUED"
