#!/usr/bin/python3
"""Gresho-Chan vortex (ics.generator: gresho; configs/gresho.yaml) against the exact profile.

    /usr/bin/python3 scripts/hydro/gresho.py OUTPUT_DIR [--snapshot N] [--png gresho.png]

The generator (src/ics/gresho.cpp) fills the periodic slab [0,1) x [0,1) x [0, layers/n)
with the vortex axis at x = y = 0.5; the exact solution is steady, v_phi(r) = 5 r (r < 0.2),
2 - 5 r (r < 0.4), 0 beyond (scripts/exact/gresho.py). r and v_phi are taken in the x-y
plane from the axis (nearest periodic image).

Figures (printed as one JSON object):
  l1_velocity           mean over the particles within r < 0.5 of |v_phi - v_exact(r)|
                        (scripts/exact/gresho.py l1_velocity_error), also relative to the
                        peak velocity 1
  l1_velocity_start     the same for snapshot 0 (zero but for the IC's rounding)
  v_r_rms, v_z_rms      rms radial and vertical velocity within r < 0.5 (exact: 0)
  peak_v_phi            the largest v_phi binned in r (bins of 1/n) and where it sits
                        (exact: 1 at r = 0.2)
As a module: figures = analyse(output_dir, snapshot=None); plot(output_dir, snapshot, png).
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from snapshot import bin_means, exact_module, main, read_snapshot  # noqa: E402

exact = exact_module("gresho")
AXIS = (0.5, 0.5)
R_MAX = 0.5


def cylindrical(snap):
    """r, v_phi, v_r in the x-y plane about the axis, and v_z."""
    d = snap.gas["Coordinates"][:, :2] - np.asarray(AXIS)
    if snap.periodic:
        d -= snap.box[:2] * np.round(d / snap.box[:2])
    r = np.hypot(d[:, 0], d[:, 1])
    v = snap.gas["Velocities"]
    safe = np.maximum(r, 1e-300)
    v_phi = (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0]) / safe
    v_r = (d[:, 0] * v[:, 0] + d[:, 1] * v[:, 1]) / safe
    return r, v_phi, v_r, v[:, 2]


def analyse(output_dir, snapshot=None):
    snap = read_snapshot(output_dir, snapshot)
    r, v_phi, v_r, v_z = cylindrical(snap)
    start = read_snapshot(output_dir, 0)
    r0, v_phi0, _, _ = cylindrical(start)
    n = float(snap.param("ics.n", 32))
    inside = r < R_MAX
    edges = np.arange(0.0, R_MAX + 0.5 / n, 1.0 / n)
    binned, counts = bin_means(r, v_phi, edges)
    k = int(np.nanargmax(binned))
    l1 = exact.l1_velocity_error(r, v_phi, R_MAX)
    return {
        "problem": "gresho",
        "snapshot": snap.path.name,
        "time": snap.time,
        "n": n,
        "layers": snap.param("ics.layers"),
        "particles": int(len(r)),
        "particles_within_r_max": int(inside.sum()),
        "r_max": R_MAX,
        "l1_velocity": l1,
        "l1_velocity_start": exact.l1_velocity_error(r0, v_phi0, R_MAX),
        "v_r_rms": float(np.sqrt(np.mean(v_r[inside] ** 2))),
        "v_z_rms": float(np.sqrt(np.mean(v_z[inside] ** 2))),
        "peak_v_phi": float(binned[k]),
        "peak_v_phi_radius": float(0.5 * (edges[k] + edges[k + 1])),
    }


def plot(output_dir, snapshot, png):
    import matplotlib.pyplot as plt

    snap = read_snapshot(output_dir, snapshot)
    r, v_phi, _, _ = cylindrical(snap)
    sel = r < 0.6
    re = np.linspace(0.0, 0.6, 1201)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(r[sel], v_phi[sel], ".", ms=1.0, color="C0", alpha=0.4, rasterized=True,
            label="particles")
    ax.plot(re, exact.velocity(re), "-", color="C3", lw=1.2, label="exact")
    ax.set_xlabel("r")
    ax.set_ylabel("$v_\\phi$")
    ax.set_xlim(0, 0.6)
    ax.legend(loc="upper right", markerscale=8)
    l1 = exact.l1_velocity_error(r, v_phi, R_MAX)
    ax.set_title(f"Gresho-Chan vortex, {len(r)} particles (n = {snap.param('ics.n')}), "
                 f"t = {snap.time:g}, L1(v_phi) = {l1:.4f}")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(__doc__.split("\n\n")[0], analyse, plot))
