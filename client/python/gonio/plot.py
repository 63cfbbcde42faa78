"""Matplotlib figures of a BRDF database (python3-matplotlib).

    fig = gonio.plot.polar(db, theta=30)       # the BRDF in the plane of incidence
    fig = gonio.plot.spectrum(db, theta=0)     # reflectance and transmittance spectra
    fig.savefig("film.png")

Figures are made with matplotlib.figure.Figure directly (no pyplot state), so they work in
scripts, notebooks and threads alike; pass ``ax`` to draw into an existing axes instead.
"""

import numpy as np
from matplotlib.figure import Figure

from . import colour


def _pick_bins(db, wavelengths):
    nm = db.wavelengths
    if wavelengths is None:
        # Five bins spread over the spectrum.
        return sorted(set(np.linspace(0, len(nm) - 1, min(5, len(nm))).round().astype(int)))
    return [int(np.argmin(np.abs(nm - w))) for w in np.atleast_1d(wavelengths)]


def plane_of_incidence(db, theta, phi=0.0, samples=721):
    """The BRDF/BTDF along the plane of incidence of (theta, phi): returns (alpha, f) with alpha
    the outgoing direction's signed angle in degrees from the normal (positive towards the mirror
    direction, |alpha| > 90 transmitted: alpha = 180 - theta is straight through) and f of shape
    (samples, bins) in 1/sr."""
    alpha = np.linspace(-180.0, 180.0, samples)
    t = np.abs(alpha)
    p = np.where(alpha >= 0, phi + 180.0, phi) % 360.0
    wo = np.stack([t, p], axis=1)
    f = db.eval(np.array([theta, phi], dtype=float), wo)
    return alpha, f


def polar(db, theta, phi=0.0, wavelengths=None, ax=None):
    """Polar plot of f * |cos theta_o| in the plane of incidence for a few wavelengths (their bins'
    display colours) and the mean over bins (black); the incident direction is marked."""
    if ax is None:
        fig = Figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="polar")
    else:
        fig = ax.figure
    alpha, f = plane_of_incidence(db, theta, phi)
    weight = np.abs(np.cos(np.radians(alpha)))
    nm = db.wavelengths
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    for b in _pick_bins(db, wavelengths):
        ax.plot(np.radians(alpha), f[:, b] * weight, color=colour.wavelength_colour(nm[b]),
                lw=1.2, label=f"{nm[b]:.0f} nm")
    ax.plot(np.radians(alpha), f.mean(axis=1) * weight, color="k", lw=1.6, label="mean")
    top = max(float((f.mean(axis=1) * weight).max()), 1e-12)
    ax.annotate("", xy=(0, 0), xytext=(np.radians(-theta), 1.05 * top),
                arrowprops=dict(arrowstyle="->", color="0.4"))
    info = db.info()
    ax.set_title(f"{info['material']}: f·|cos θo| (1/sr), incident θ={theta:g}°, φ={phi:g}°",
                 fontsize=9)
    ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.1, -0.1))
    return fig


def spectrum(db, theta, phi=0.0, ax=None):
    """Directional-hemispherical reflectance and transmittance against wavelength at (theta,
    phi), with the reflected colour (sRGB under D65) as a swatch."""
    if ax is None:
        fig = Figure(figsize=(6, 4))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    nm = db.wavelengths
    r, t = db.albedo(theta, phi)
    ax.plot(nm, r, "o-", color="tab:red", label="reflectance")
    ax.plot(nm, t, "s-", color="tab:blue", label="transmittance")
    ax.set_xlabel("wavelength (nm)")
    ax.set_ylabel("albedo")
    ax.set_ylim(0, max(1e-3, float(max(r.max(), t.max()))) * 1.1)
    rgb = colour.srgb(r, db=db)
    ax.add_patch(_swatch(ax, rgb))
    info = db.info()
    ax.set_title(f"{info['material']}: albedo at θ={theta:g}°, φ={phi:g}°", fontsize=9)
    ax.legend(fontsize=8, loc="upper right")
    return fig


def _swatch(ax, rgb):
    from matplotlib.patches import Rectangle
    return Rectangle((0.02, 0.85), 0.08, 0.12, transform=ax.transAxes, facecolor=tuple(rgb),
                     edgecolor="k", lw=0.5)
