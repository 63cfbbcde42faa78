"""gonio.run of the paper's thin-film-310.5 at normal incidence against the closed-form film
reflectance averaged over each bin (DESIGN.md: a bin's value is the mean over it uniformly in
wavenumber), computed here in NumPy as tests/client/figure10_test.cpp does in C++."""

import numpy as np

import gonio

FILM_INDEX = 2.3
OPTICAL_THICKNESS_NM = 310.5
TOLERANCE = 1e-4  # the bound; the error achieved is ~1e-8 (printed)


def airy_reflectance(sigma):
    """Normal-incidence reflectance of a non-absorbing film in air (Born and Wolf 1.6.4):
    r = (r01 + r12 e^{2i delta}) / (1 + r01 r12 e^{2i delta}), delta = 2 pi n d sigma, with
    r01 = (1 - n) / (1 + n) and r12 = -r01 (the black backing has index 1). sigma in 1/nm."""
    r01 = (1 - FILM_INDEX) / (1 + FILM_INDEX)
    r12 = -r01
    phase = np.exp(2j * 2 * np.pi * OPTICAL_THICKNESS_NM * sigma)
    return np.abs((r01 + r12 * phase) / (1 + r01 * r12 * phase)) ** 2


def bin_average(lo_nm, hi_nm, intervals=4000):
    """Mean of airy_reflectance over sigma in [1/hi, 1/lo]: composite Simpson."""
    s = np.linspace(1 / hi_nm, 1 / lo_nm, intervals + 1)
    w = np.ones(intervals + 1)
    w[1:-1:2], w[2:-1:2] = 4, 2
    return (w * airy_reflectance(s)).sum() * (s[1] - s[0]) / 3 / (s[-1] - s[0])


def test_thin_film_normal_incidence_matches_airy_bin_averages():
    updates = []
    db = gonio.run("thin-film-310.5", theta=[0], rays=64, progress=updates.append)
    assert updates and updates[-1]["state"] == "SUCCEEDED"
    nm = db.wavelengths
    r, t = db.albedo(0)
    edges = np.linspace(380, 780, 21)
    np.testing.assert_allclose(nm, 0.5 * (edges[1:] + edges[:-1]))
    expected = np.array([bin_average(lo, hi) for lo, hi in zip(edges[:-1], edges[1:])])
    diff = np.abs(r - expected)
    print(f"thin-film-310.5: max |R - Airy bin average| = {diff.max():.3e} "
          f"(tolerance {TOLERANCE})")
    assert diff.max() < TOLERANCE, np.column_stack([nm, r, expected])
    assert (t == 0).all()  # the black backing absorbs what the film transmits
    # The film's colour varies strongly over the spectrum: not a flat reflector.
    assert expected.max() - expected.min() > 0.2
