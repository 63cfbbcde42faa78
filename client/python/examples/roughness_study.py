#!/usr/bin/env python3
"""Roughness study: how the glossy lobe of a rough clear interface widens with its RMS height.

The paper's Figure 6 surfaces (Gaussian rough interfaces, correlation length 20 um, RMS height
1.5, 3 and 6 um, so Beckmann roughness alpha = 2 rms / l = 0.15, 0.3, 0.6) are simulated at one
incident angle; the plot shows the BRDF in the plane of incidence. At the mirror direction a
Beckmann lobe's value goes as 1 / alpha^2 (the slope density at the normal is 1 / (pi alpha^2)),
so doubling the roughness should quarter it; the script prints f * alpha^2 to show it.

    PYTHONPATH=build/client/python /usr/bin/python3 client/python/examples/roughness_study.py
"""

import argparse

import numpy as np
from matplotlib.figure import Figure

import gonio
import gonio.plot

SURFACES = [("rough-interface-1.5", 0.15), ("rough-interface-3", 0.3), ("rough-interface-6", 0.6)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--theta", type=float, default=30.0, help="incident angle, degrees")
    ap.add_argument("--rays", type=int, default=20000)
    ap.add_argument("-o", "--out", default="roughness_study.png")
    args = ap.parse_args()

    fig = Figure(figsize=(10, 4.5))
    ax_f = fig.add_subplot(1, 2, 1)
    ax_p = fig.add_subplot(1, 2, 2, projection="polar")
    mirror_values = []
    for (name, alpha), color in zip(SURFACES, ["tab:blue", "tab:orange", "tab:red"]):
        db = gonio.run(name, theta=[args.theta], rays=args.rays)
        a, f = gonio.plot.plane_of_incidence(db, args.theta)
        mean = f.mean(axis=1)  # a clear interface: nearly flat over wavelength
        refl = np.abs(a) <= 90
        ax_f.semilogy(a[refl], np.maximum(mean[refl], 1e-4), color=color,
                      label=f"{name} (alpha {alpha:g})")
        # The lobe's height at the mirror direction (theta, phi + 180).
        mirror = float(db.eval([args.theta, 0.0], [args.theta, 180.0]).mean())
        mirror_values.append(mirror)
        r, _ = db.albedo(args.theta)
        print(f"{name}: alpha {alpha:g}, f at the mirror direction {mirror:.4g} /sr, "
              f"f * alpha^2 {mirror * alpha ** 2:.4g}, reflectance {r.mean():.4f}")
        gonio.plot.polar(db, args.theta, wavelengths=[], ax=ax_p)
        ax_p.lines[-1].set_color(color)
    ax_f.axvline(args.theta, color="0.6", ls=":", lw=1)
    ax_f.set_xlabel("outgoing angle in the plane of incidence (degrees; + towards mirror)")
    ax_f.set_ylabel("BRDF, mean over bins (1/sr; floor 1e-4)")
    ax_f.set_title(f"Rough interfaces at incidence {args.theta:g} deg", fontsize=10)
    ax_f.legend(fontsize=8)
    ax_p.set_title("f·|cos θo| in the plane of incidence", fontsize=9)
    ax_p.get_legend().remove()
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    if not all(v2 < v1 for v1, v2 in zip(mirror_values, mirror_values[1:])):
        raise SystemExit(f"mirror-direction values {mirror_values} do not fall with roughness")


if __name__ == "__main__":
    main()
