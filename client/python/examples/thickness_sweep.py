#!/usr/bin/env python3
"""Thickness sweep of a thin film: the interference colour against the film's optical thickness.

Each thickness is one material (the paper's Figure 9 film, index 2.3 over black, with its
optical thickness changed), simulated at normal incidence; the plot shows the CIELAB hue and
chroma of the reflected colour against thickness, each point in its own sRGB colour.

    PYTHONPATH=build/client/python /usr/bin/python3 client/python/examples/thickness_sweep.py
    ... --coordinator HOST:PORT     # submit every material to a coordinator instead
"""

import argparse

import numpy as np
from matplotlib.figure import Figure

import gonio


def film(optical_thickness_nm):
    m = gonio.Material.preset("thin-film-310.5").proto
    m.name = f"film-{optical_thickness_nm:g}"
    m.description = f"film of index 2.3, optical thickness {optical_thickness_nm:g} nm"
    m.layers[0].optical_thickness_nm = optical_thickness_nm
    return gonio.Material.from_proto(m)


def reflectances(materials, rays, coordinator, workdir):
    """Normal-incidence reflectance spectra, one row per material."""
    if coordinator is None:
        return np.array([gonio.run(m, theta=[0], rays=rays).albedo(0)[0] for m in materials])
    client = gonio.Client(coordinator)
    jobs = [client.submit(m, theta=[0], rays=rays) for m in materials]  # all queued at once
    rows = []
    for m, job in zip(materials, jobs):
        final = list(client.watch(job))[-1]
        if final["state"] != "SUCCEEDED":
            raise RuntimeError(f"{m.name}: job {job} {final['state']}: {final['error']}")
        path = f"{workdir}/{m.name}.db"
        client.download(job, path)
        rows.append(gonio.open(path).albedo(0)[0])
    return np.array(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--coordinator", help="HOST:PORT (default: run each job in this process)")
    ap.add_argument("--rays", type=int, default=200)
    ap.add_argument("--thickness", default="150:700:25",
                    help="optical thicknesses in nm, START:STOP:STEP (STOP included)")
    ap.add_argument("--workdir", default=".", help="where downloaded databases go")
    ap.add_argument("-o", "--out", default="thickness_sweep.png")
    args = ap.parse_args()

    start, stop, step = map(float, args.thickness.split(":"))
    thickness = np.arange(start, stop + step / 2, step)
    materials = [film(t) for t in thickness]
    r = reflectances(materials, args.rays, args.coordinator, args.workdir)
    hue = gonio.colour.hue(r)
    chroma = gonio.colour.chroma(r)
    rgb = gonio.colour.srgb(r)

    fig = Figure(figsize=(7, 5.5))
    ax_h, ax_c = fig.subplots(2, 1, sharex=True)
    ax_h.plot(thickness, hue, color="0.7", lw=0.8, zorder=1)
    ax_h.scatter(thickness, hue, c=rgb, s=70, edgecolors="k", linewidths=0.5, zorder=2)
    ax_h.set_ylabel("CIELAB hue h_ab (degrees)")
    ax_h.set_ylim(0, 360)
    ax_h.set_yticks([0, 90, 180, 270, 360])
    ax_h.set_title("Thin film n = 2.3 over black at normal incidence (D65)", fontsize=10)
    ax_c.bar(thickness, chroma, width=0.8 * step, color=rgb, edgecolor="k", linewidth=0.5)
    ax_c.set_ylabel("chroma C*ab")
    ax_c.set_xlabel("optical thickness n·d (nm)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    for t, h, c in zip(thickness, hue, chroma):
        print(f"{t:7.1f} nm  hue {h:6.1f}  chroma {c:5.1f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
