"""db.eval_mueller (issue 32) against `gonio eval --mueller --json`: the Mueller BRDF of a
polarimetric smooth dielectric run, shape (N, bins, 4, 4), bit for bit with the CLI at random
pairs, element 00 equal to db.eval, and at the mirror direction Fresnel's normalised matrix."""
import json

import numpy as np
import pytest

import gonio
from conftest import gonio_cli


@pytest.fixture(scope="module")
def dielectric_db(tmp_path_factory):
    d = tmp_path_factory.mktemp("mueller")
    material = d / "dielectric.textproto"
    material.write_text('name: "black-dielectric-1.5"\nbacking { kind: BLACK index: 1.5 }\n')
    path = d / "dielectric.db"
    r = gonio_cli("run", material, "--theta", "30,35,40", "--rays", "16", "--wavelengths", "4",
                  "--polarimetric", "-o", path, "--quiet")
    assert r.returncode == 0, r.stderr
    return gonio.open(path)


def test_eval_mueller_shape_and_cli(dielectric_db):
    rng = np.random.default_rng(32)
    n = 200
    wi = np.stack([rng.uniform(30, 40, n), rng.uniform(0, 360, n)], axis=1).round(6)
    wo = np.stack([np.degrees(np.arccos(rng.uniform(0, 1, n))), rng.uniform(0, 360, n)],
                  axis=1).round(6)
    m = dielectric_db.eval_mueller(wi, wo)
    assert m.shape == (n, dielectric_db.bins, 4, 4)
    np.testing.assert_array_equal(m[:, :, 0, 0], dielectric_db.eval(wi, wo))
    for i in rng.choice(n, 5, replace=False):
        r = gonio_cli("eval", dielectric_db.path, "--in", f"{wi[i][0]!r},{wi[i][1]!r}",
                      "--out", f"{wo[i][0]!r},{wo[i][1]!r}", "--mueller", "--json")
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["mueller"] == m[i].tolist()
    one = dielectric_db.eval_mueller([35, 0], [35, 180])
    assert one.shape == (dielectric_db.bins, 4, 4)


def test_mirror_matrix_is_fresnels(dielectric_db):
    n, theta = 1.5, 35.0
    m = dielectric_db.eval_mueller([theta, 0], [theta, 180])
    t = np.radians(theta)
    ct = np.sqrt(1 - (np.sin(t) / n) ** 2)
    rs = (np.cos(t) - n * ct) / (np.cos(t) + n * ct)
    rp = (n * np.cos(t) - ct) / (n * np.cos(t) + ct)
    want = np.zeros((4, 4))
    want[0, 0] = want[1, 1] = 1
    want[0, 1] = want[1, 0] = (rs**2 - rp**2) / (rs**2 + rp**2)
    want[2, 2] = want[3, 3] = 2 * rs * rp / (rs**2 + rp**2)
    for b in range(dielectric_db.bins):
        np.testing.assert_allclose(m[b] / m[b, 0, 0], want, atol=1e-9)


def test_plain_database_refuses(tmp_path):
    path = tmp_path / "plain.db"
    r = gonio_cli("run", "thin-film-310.5", "--theta", "0", "--rays", "16", "--wavelengths", "4",
                  "-o", path, "--quiet")
    assert r.returncode == 0, r.stderr
    with pytest.raises(Exception, match="polarimetric"):
        gonio.open(path).eval_mueller([0, 0], [0, 0])
