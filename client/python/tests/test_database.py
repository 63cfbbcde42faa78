"""gonio.Database against the CLI: eval bit for bit with `gonio eval --json` at a sample of 10^5
random pairs and at least 50x faster per pair than one CLI call per pair; albedo bit for bit with
`gonio albedo --json`; info as `gonio info --json`; sample/pdf by a chi-square test."""

import json
import time

import numpy as np
import pytest
from scipy import stats

import gonio
from conftest import gonio_cli, gonio_json

N_PAIRS = 100_000
N_CLI = 25  # CLI calls: the sample compared bit for bit, and the per-pair timing reference


def random_pairs(db, n, rng):
    """wi with theta in the sampled range, wo over the whole sphere (reflected and transmitted),
    as (n, 2) angles in degrees; values round to 6 decimals so the CLI's text gets the same
    doubles (repr would too, but short arguments are easier to read in a failure)."""
    info = db.info()
    wi = np.stack([rng.uniform(info["min_theta_deg"], info["max_theta_deg"], n),
                   rng.uniform(0, 360, n)], axis=1).round(6)
    wo = np.stack([np.degrees(np.arccos(rng.uniform(-1, 1, n))),
                   rng.uniform(0, 360, n)], axis=1).round(6)
    return wi, wo


def test_eval_matches_cli_bit_for_bit_and_is_50x_faster(paint_db):
    rng = np.random.default_rng(12)
    wi, wo = random_pairs(paint_db, N_PAIRS, rng)
    start = time.perf_counter()
    f = paint_db.eval(wi, wo)
    python_s = time.perf_counter() - start
    assert f.shape == (N_PAIRS, paint_db.bins)
    assert np.isfinite(f).all() and (f >= 0).all()
    assert (f.max(axis=1) > 0).mean() > 0.3  # most reflected directions see light

    picks = rng.choice(N_PAIRS, N_CLI, replace=False)
    cli_s = 0.0
    for i in picks:
        a, b = wi[i], wo[i]
        start = time.perf_counter()
        r = gonio_cli("eval", paint_db.path, "--in", f"{a[0]!r},{a[1]!r}",
                      "--out", f"{b[0]!r},{b[1]!r}", "--json")
        cli_s += time.perf_counter() - start
        assert r.returncode == 0, r.stderr
        j = json.loads(r.stdout)
        assert j["wavelengths_nm"] == paint_db.wavelengths.tolist()
        # Bit for bit: %.17g parses back to the same double, so list equality is exact.
        assert j["value"] == f[i].tolist(), f"pair {i}: wi {a}, wo {b}"
    per_pair_python = python_s / N_PAIRS
    per_pair_cli = cli_s / N_CLI
    ratio = per_pair_cli / per_pair_python
    print(f"eval: {N_PAIRS / python_s:.3g} pairs/s through Python, CLI {1 / per_pair_cli:.3g} "
          f"pairs/s: {ratio:.0f}x")
    assert ratio >= 50


def test_eval_vectors_equal_angles(paint_db):
    rng = np.random.default_rng(3)
    wi, wo = random_pairs(paint_db, 2000, rng)

    def vec(a):
        t, p = np.radians(a[:, 0]), np.radians(a[:, 1])
        return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=1)

    fa = paint_db.eval(wi, wo)
    fv = paint_db.eval(vec(wi), vec(wo))
    # The same function; the conversions differ by rounding only.
    np.testing.assert_allclose(fv, fa, rtol=1e-6, atol=1e-9 * fa.max())
    # One wi for many wo broadcasts; single pairs give one spectrum.
    row = paint_db.eval(wi[0], wo[:10])
    np.testing.assert_array_equal(row, paint_db.eval(np.repeat(wi[:1], 10, axis=0), wo[:10]))
    np.testing.assert_array_equal(paint_db.eval(wi[5], wo[5]), fa[5])


@pytest.mark.parametrize("theta", [0.0, 30.0, 45.0, 60.0])
def test_albedo_matches_cli_bit_for_bit(paint_db, theta):
    j = gonio_json("albedo", paint_db.path, "--theta", repr(theta))
    r, t = paint_db.albedo(theta)
    assert j["wavelengths_nm"] == paint_db.wavelengths.tolist()
    assert j["reflectance"] == r.tolist()
    assert j["transmittance"] == t.tolist()
    assert (r > 0).all() and (r < 1).all()


def test_info_matches_cli(paint_db):
    j = gonio_json("info", paint_db.path)
    i = paint_db.info()
    for key in ("material", "wavelengths_nm", "records", "cells", "cells_per_level", "frame",
                "sha256", "bytes", "min_nm", "max_nm"):
        assert i[key] == j[key], key
    assert [(s["theta_deg"], s["rays"]) for s in i["incident"]] == \
        [(s["theta_deg"], s["rays"]) for s in j["incident"]]
    assert i["plan"]["rays"] == 2000 and i["plan"]["theta_deg"] == [0, 30, 60]


def sphere_bins(n_mu=24, n_phi=24):
    """Equal-solid-angle bins of the whole sphere: equal steps in cos(theta), equal in phi."""
    return np.linspace(-1, 1, n_mu + 1), np.linspace(0, 2 * np.pi, n_phi + 1)


@pytest.mark.parametrize("view", [(0.0, 0.0), (30.0, 0.0), (47.5, 0.0)])
def test_sample_and_pdf_pass_chi_square(paint_db, view):
    """pbrt's test: histogram Sample's directions over sphere bins and compare with the counts
    that Pdf integrated over each bin predicts (chi-square, bins with expected < 5 pooled)."""
    rng = np.random.default_rng(7)
    n = 200_000
    wo = np.array(view)
    u = rng.random((n, 3))
    wi, value, pdf = paint_db.sample(wo, u)
    ok = pdf > 0
    assert ok.mean() > 0.99
    # value and pdf are eval and pdf at the sampled direction.
    k = np.flatnonzero(ok)[:500]
    np.testing.assert_allclose(pdf[k], paint_db.pdf(wi[k], wo), rtol=1e-12)
    mu_edges, phi_edges = sphere_bins()
    mu = np.clip(wi[ok, 2], -1, 1)
    phi = np.arctan2(wi[ok, 1], wi[ok, 0]) % (2 * np.pi)
    observed, _, _ = np.histogram2d(mu, phi, bins=[mu_edges, phi_edges])

    # Expected: the pdf integrated over each bin by the midpoint rule on a fine grid (d omega =
    # d mu d phi).
    sub = 16
    fine_mu = np.linspace(-1, 1, (len(mu_edges) - 1) * sub + 1)
    fine_phi = np.linspace(0, 2 * np.pi, (len(phi_edges) - 1) * sub + 1)
    mc = 0.5 * (fine_mu[1:] + fine_mu[:-1])
    pc = 0.5 * (fine_phi[1:] + fine_phi[:-1])
    M, P = np.meshgrid(mc, pc, indexing="ij")
    s = np.sqrt(np.clip(1 - M ** 2, 0, None))
    dirs = np.stack([s * np.cos(P), s * np.sin(P), M], axis=-1).reshape(-1, 3)
    dens = paint_db.pdf(dirs, wo).reshape(M.shape)
    cell = (fine_mu[1] - fine_mu[0]) * (fine_phi[1] - fine_phi[0])
    integral = dens.sum() * cell
    assert integral == pytest.approx(1.0, abs=0.01)
    expected = dens.reshape(len(mu_edges) - 1, sub, len(phi_edges) - 1, sub).sum(axis=(1, 3))
    expected *= cell * ok.sum() / integral

    obs, exp = observed.ravel(), expected.ravel()
    order = np.argsort(exp)
    obs, exp = obs[order], exp[order]
    small = exp < 5
    pooled_o = np.append(obs[~small], obs[small].sum())
    pooled_e = np.append(exp[~small], exp[small].sum())
    keep = pooled_e > 0
    chi2 = ((pooled_o[keep] - pooled_e[keep]) ** 2 / pooled_e[keep]).sum()
    dof = keep.sum() - 1
    p = stats.chi2.sf(chi2, dof)
    print(f"view {view}: pdf integral {integral:.5f}; chi-square {chi2:.1f}, {dof} dof, p {p:.3g}")
    assert p > 1e-3


def test_wavelengths(paint_db):
    nm = paint_db.wavelengths
    np.testing.assert_array_equal(nm, np.arange(390, 780, 20))
