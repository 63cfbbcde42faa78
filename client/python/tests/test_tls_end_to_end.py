"""Issue 27: every path a user reads a job by, over TLS with tokens, end to end. A coordinator
with a certificate from a CA this test makes (the openssl commands of the README), its tokens,
and the dashboard on HTTPS; a worker that trusts the CA and sends its token. Alice submits with
the Python Client; then `gonio eval --job`, `gonio plot --job` and `gonio render --job` through
the CLI and the dashboard's JSON API over HTTPS give what the downloaded database gives locally,
byte for byte where the output is a file. Bob's token, no token, and a plain connection are
refused on each path. Loopback only."""

import json
import os
import ssl
import subprocess
import urllib.error
import urllib.request

import pytest

import gonio
from conftest import binary
from test_client import Daemon

ALICE = "a11ce-tls-0123456789abcdef0123456789"
BOB = "b0b-tls-0123456789abcdef0123456789ab"
WORKER = "w0rker-tls-0123456789abcdef01234567"

PLAN = dict(theta=[0, 30, 60], rays=1500)


def openssl(cwd, *args):
    r = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


@pytest.fixture
def farm(tmp_path):
    d = str(tmp_path)
    openssl(d, "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
            "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=gonio ca",
            "-addext", "basicConstraints=critical,CA:TRUE",
            "-addext", "keyUsage=critical,keyCertSign,cRLSign")
    (tmp_path / "server.ext").write_text(
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth\n")
    openssl(d, "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
            "-keyout", "server.key", "-out", "server.csr", "-subj", "/CN=localhost")
    openssl(d, "x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-out", "server.pem", "-days", "2", "-extfile", "server.ext")
    tokens = tmp_path / "tokens"
    tokens.write_text(f"{ALICE} client alice\n{BOB} client bob\n{WORKER} worker w1\n")
    tokens.chmod(0o600)
    (tmp_path / "w1.token").write_text(WORKER + "\n")
    c = Daemon([binary("gonio-coordinator"), "--listen", "127.0.0.1:0", "--http-listen",
                "127.0.0.1:0", "--data-dir", str(tmp_path / "data"), "--tls-cert",
                str(tmp_path / "server.pem"), "--tls-key", str(tmp_path / "server.key"),
                "--tokens", str(tokens)], str(tmp_path / "coordinator"))
    w = None
    try:
        c.address = "127.0.0.1:" + c.wait_for_line("listening on ").rsplit(":", 1)[1]
        c.http_port = int(c.wait_for_line("dashboard on ").rsplit(":", 1)[1])
        c.ca = str(tmp_path / "ca.pem")
        w = Daemon([binary("gonio-worker"), "--coordinator", c.address, "--threads", "1",
                    "--name", "w1", "--tls-ca", c.ca, "--token-file", str(tmp_path / "w1.token")],
                   str(tmp_path / "worker"))
        yield c
    finally:
        if w is not None:
            w.stop()
        c.stop()


def cli(farm, tmp_path, token, *args, tls=True):
    """`gonio ARGS --coordinator ADDR --tls-ca CA` with GONIO_TOKEN=token (none when None)."""
    env = {k: v for k, v in os.environ.items() if k not in ("GONIO_TOKEN", "GONIO_COORDINATOR")}
    env["GONIO_CACHE_DIR"] = str(tmp_path / "cache")
    if token is not None:
        env["GONIO_TOKEN"] = token
    argv = [binary("gonio"), *map(str, args), "--coordinator", farm.address]
    if tls:
        argv += ["--tls-ca", farm.ca]
    return subprocess.run(argv, capture_output=True, text=True, timeout=300, env=env,
                          cwd=str(tmp_path))


def local(tmp_path, *args):
    r = subprocess.run([binary("gonio"), *map(str, args)], capture_output=True, text=True,
                       timeout=300, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    return r


def https(farm, path, token, context, body=None):
    req = urllib.request.Request(f"https://127.0.0.1:{farm.http_port}{path}",
                                 data=None if body is None else json.dumps(body).encode())
    if body is not None:
        req.add_header("Content-Type", "application/json")
    if token is not None:
        req.add_header("Authorization", f"Bearer {token}")
    with urllib.request.urlopen(req, context=context, timeout=30) as resp:
        return json.loads(resp.read())


def test_every_client_path_over_tls_with_tokens(farm, tmp_path):
    # Python Client: submit, watch to the end, download.
    alice = gonio.Client(farm.address, token=ALICE, tls_ca=farm.ca)
    job = alice.submit("paint-rough-3", **PLAN)
    states = [u["state"] for u in alice.watch(job)]
    assert states[-1] == "SUCCEEDED", (states, open(farm.err_path).read())
    db = str(tmp_path / "job.db")
    got = alice.download(job, db)
    assert got["bytes"] == os.path.getsize(db) > 0
    print(f"python: {job} {states[-1]}, {got['bytes']} bytes, sha256 {got['sha256'][:12]}")

    # eval --job: the coordinator's BrdfService gives the local query's values.
    where = ["--in", "30,0", "--out", "25,180"]
    remote = cli(farm, tmp_path, ALICE, "eval", "--job", job, *where, "--json")
    assert remote.returncode == 0, remote.stderr
    mine = json.loads(local(tmp_path, "eval", db, *where, "--json").stdout)
    theirs = json.loads(remote.stdout)
    assert theirs["value"] == pytest.approx(mine["value"], rel=1e-12)
    assert max(theirs["value"]) > 0
    print(f"eval --job: {len(theirs['value'])} bins, first {theirs['value'][0]:.5f} /sr")

    # plot --job and render --job: the same file as from the downloaded database.
    for what, extra in (("plot", ["--theta", "30"]),
                        ("render", ["--size", "48x32", "--spp", "2", "--scene", "sphere"])):
        r = cli(farm, tmp_path, ALICE, what, "--job", job, *extra, "-o", f"remote-{what}.png")
        assert r.returncode == 0, r.stderr
        local(tmp_path, what, db, *extra, "-o", f"local-{what}.png")
        remote_png = (tmp_path / f"remote-{what}.png").read_bytes()
        assert remote_png[:8] == b"\x89PNG\r\n\x1a\n"
        assert remote_png == (tmp_path / f"local-{what}.png").read_bytes(), what
        print(f"{what} --job: {len(remote_png)} bytes, the same as from the local database")

    # Refused: bob's token, no token, a plain connection to the TLS port.
    for token, tls, expect in ((BOB, True, "bob may not query"), (None, True, "no token"),
                               (ALICE, False, "")):
        r = cli(farm, tmp_path, token, "eval", "--job", job, *where, "--json", tls=tls)
        assert r.returncode != 0, (token, tls, r.stdout)
        assert expect in r.stderr, (token, tls, r.stderr)
        assert r.stdout == "", r.stdout
        print(f"eval --job as {'bob' if token == BOB else token and 'alice' or 'nobody'}"
              f"{'' if tls else ' in clear'}: refused, {r.stderr.strip().splitlines()[-1][:90]}")

    # The dashboard over HTTPS, trusting the test's CA.
    ctx = ssl.create_default_context(cafile=farm.ca)
    listed = https(farm, "/api/jobs", ALICE, ctx)
    assert job in json.dumps(listed)
    detail = https(farm, f"/api/jobs/{job}", ALICE, ctx)
    assert "SUCCEEDED" in json.dumps(detail), detail
    evaluated = https(farm, f"/api/jobs/{job}/evaluate", ALICE, ctx,
                      body={"incoming": [{"theta_deg": 30, "phi_deg": 0}],
                            "outgoing": [{"theta_deg": 25, "phi_deg": 180}]})
    assert evaluated["value"][0]["value"] == pytest.approx(mine["value"], rel=1e-12)
    print(f"dashboard over https: the job SUCCEEDED, evaluate gives eval's "
          f"{len(mine['value'])} values")
    with pytest.raises(urllib.error.HTTPError) as e:
        https(farm, f"/api/jobs/{job}", BOB, ctx)
    assert e.value.code == 403
    with pytest.raises(urllib.error.HTTPError) as e:
        https(farm, "/api/jobs", None, ctx)
    assert e.value.code == 401
    # A client that does not trust the CA does not get through, nor does plain HTTP.
    with pytest.raises(urllib.error.URLError):
        https(farm, "/api/jobs", ALICE, ssl.create_default_context())
    with pytest.raises(Exception):
        urllib.request.urlopen(f"http://127.0.0.1:{farm.http_port}/api/jobs", timeout=10).read()
