#!/usr/bin/env python3
"""Paint design from instrument readings: which roughness and pigment size give this look?

A "lab sample" is paint-rough-3 made with a top RMS height and a sphere diameter the script keeps
to itself; gonio.measure reads it as an appearance lab would (gloss at 20, 60, 85 degrees and
CIELAB at 45 degrees incidence, aspecular -15 ... 110). gonio.sweep shows how gloss falls with
roughness, and gonio.design finds both values back from the readings alone by the response
surface (method="surface": a quadratic fitted to each reading over a grid of runs, each reading
weighted by its own noise; the gloss carries the roughness, the hemispherical colour the sphere
size). The figure: gloss against roughness from the sweep, the sample's readings and the
recovered roughness.

    PYTHONPATH=build/client/python /usr/bin/python3 client/python/examples/paint_design.py
"""

import argparse
import os
import tempfile

from matplotlib.figure import Figure

import gonio

RMS = "layers[0].top.gaussian.rms_height_um"
DIAMETER = "layers[0].spheres.diameter_um"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rays", type=int, default=2000)
    ap.add_argument("--grid", type=int, default=5)
    ap.add_argument("--max-local", type=int, default=30)
    ap.add_argument("--rms", type=float, default=2.7, help="the sample's RMS height, um")
    ap.add_argument("--diameter", type=float, default=66, help="the sample's sphere size, um")
    ap.add_argument("-o", "--out", default="paint_design.png")
    args = ap.parse_args()
    plan = dict(theta=[20, 45, 60, 85], rays=args.rays)

    with tempfile.TemporaryDirectory(prefix="paint-design-") as tmp:
        sample = gonio.sweep("paint-rough-3", {RMS: [args.rms], DIAMETER: [args.diameter]},
                             os.path.join(tmp, "sample"), **plan)
        readings = gonio.measure(sample["runs"][0]["database"], only=["gloss", "multiangle"],
                                 samples=16384)
        print("sample gloss (GU):", {k: round(v, 2) for k, v in readings["gloss"].items()})
        for a, lab in zip(readings["multiangle"]["aspecular_deg"], readings["multiangle"]["lab"]):
            print(f"  aspecular {a:5g}: L* {lab[0]:6.2f}  a* {lab[1]:6.2f}  b* {lab[2]:6.2f}")
        series = gonio.sweep("paint-rough-3", {RMS: [1, 2, 3, 4, 6]}, os.path.join(tmp, "rms"),
                             **plan)

    found = gonio.design("paint-rough-3", {RMS: (2, 4), DIAMETER: (50, 100)}, target=readings,
                         rays=args.rays, grid=args.grid, max_local=args.max_local,
                         method="surface")
    print(f"recovered {RMS} = {found['values'][RMS]:.3f} (sample {args.rms:g}), "
          f"{DIAMETER} = {found['values'][DIAMETER]:.2f} (sample {args.diameter:g}) in "
          f"{found['evaluations']} runs; residual {found['residual']:.4g}, "
          f"confirmation {found['confirmation_residual']:.4g}")

    fig = Figure(figsize=(7, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    x = [r["value"] for r in series["runs"]]
    for angle, colour in (("20", "tab:blue"), ("60", "tab:orange"), ("85", "tab:red")):
        ax.plot(x, [r["measure"]["gloss"][angle] for r in series["runs"]], "o-", color=colour,
                label=f"{angle} deg gloss (sweep, 80 um spheres)")
        ax.axhline(readings["gloss"][angle], color=colour, ls=":", lw=1)
    ax.axvline(found["values"][RMS], color="k", lw=1, label="recovered roughness")
    ax.set_xlabel("top RMS height (um)")
    ax.set_ylabel("gloss (GU)")
    ax.set_title("paint-rough-3: gloss against roughness; dotted, the sample's readings")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
