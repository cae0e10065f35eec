#!/usr/bin/python3
"""Sod shock tube (ics.generator: sod; configs/sod.yaml) against the exact Riemann solution.

    /usr/bin/python3 scripts/hydro/sod.py OUTPUT_DIR [--snapshot N] [--png sod.png]

The generator puts the interface at x0 = BoxSize_x / 2 of the box [0, L) x w x w (dense
lattice of spacing 1/n on the left, density_left and pressure_left; spacing 2/n on the right,
density_left / 8 and pressure_right); gamma is hydro.gamma of /Parameters (5/3 if absent).
Only |x - x0| < 0.5 is analysed: the mirrored tube at x = 0 = L stays out of it until
t = 0.2 for L = 2. Particles are binned in x with bins of the dense lattice spacing 1/n;
a bin's value is the mean of its particles' SPH values, and bins without particles (the
sparse side has a layer every other bin) are left out.

Figures (printed as one JSON object):
  l1_density            mean over bins of |rho_bin - rho_exact|, with rho_exact averaged over
                        each bin, over |x - x0| < 0.5
  post_shock            the plateau between contact and shock: median density and pressure
                        of the particles in its middle 60%, the exact values, relative errors
  left_star             the same for the plateau between the rarefaction tail and the contact
  shock_position        where the binned density, going right from the middle of the
                        post-shock plateau, first drops below the mean of the measured
                        post-shock plateau density and the exact right density; minus the
                        exact x0 + s t (shock_offset), and the mean smoothing length of the
                        particles within one bin of it (shock_smoothing_length)
As a module: figures = analyse(output_dir, snapshot=None); plot(output_dir, snapshot, png).
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from snapshot import bin_means, exact_module, main, read_snapshot  # noqa: E402

RiemannSolution = exact_module("riemann").RiemannSolution

HALF_WIDTH = 0.5  # analysed region |x - x0| < 0.5
PLATEAU_FRACTION = 0.6  # the middle 60% of a plateau
SUBSAMPLES = 64  # exact solution averaged over each bin at this many points


def setup(snap):
    """The exact solution, x0, the bin width, and the initial states of the run."""
    rho_l = float(snap.param("ics.density_left", 1.0))
    left = (rho_l, 0.0, float(snap.param("ics.pressure_left", 1.0)))
    right = (rho_l / 8.0, 0.0, float(snap.param("ics.pressure_right", 0.1)))
    n = snap.param("ics.n")
    if n is None:  # not a generator run: the dense spacing from the particle masses
        n = (rho_l / float(np.median(snap.gas["Masses"]))) ** (1.0 / 3.0)
    exact = RiemannSolution(left, right, snap.gamma)
    return exact, 0.5 * snap.box[0], 1.0 / float(n), left, right


def exact_bin_average(exact, edges, t, x0):
    """rho, u, P of the exact solution averaged over each bin."""
    frac = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES
    x = edges[:-1, None] + (edges[1:] - edges[:-1])[:, None] * frac[None, :]
    rho, u, p = exact.at(x.ravel(), t, x0)
    shape = x.shape
    return rho.reshape(shape).mean(1), u.reshape(shape).mean(1), p.reshape(shape).mean(1)


def plateau(x, values, lo, hi):
    """Median of values over the middle PLATEAU_FRACTION of [lo, hi]."""
    margin = 0.5 * (1.0 - PLATEAU_FRACTION) * (hi - lo)
    inside = (x > lo + margin) & (x < hi - margin)
    return float(np.median(values[inside])) if inside.any() else float("nan"), int(inside.sum())


def analyse(output_dir, snapshot=None):
    snap = read_snapshot(output_dir, snapshot)
    t = snap.time
    if not t > 0.0:
        raise ValueError(f"{snap.path}: the tube needs t > 0 (Time = {t})")
    exact, x0, dx, left, right = setup(snap)
    x = snap.gas["Coordinates"][:, 0]
    rho = snap.gas["Density"]
    p = snap.pressure
    h = snap.gas["SmoothingLength"]

    nbins = int(round(2 * HALF_WIDTH / dx))
    edges = x0 - HALF_WIDTH + dx * np.arange(nbins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    rho_bin, counts = bin_means(x, rho, edges)
    rho_exact, _, _ = exact_bin_average(exact, edges, t, x0)
    filled = counts > 0
    l1 = float(np.mean(np.abs(rho_bin[filled] - rho_exact[filled])))

    _, tail, contact, shock, _ = exact.wave_speeds()
    x_tail, x_contact, x_shock = x0 + tail * t, x0 + contact * t, x0 + shock * t
    post_rho, post_count = plateau(x, rho, x_contact, x_shock)
    post_p, _ = plateau(x, p, x_contact, x_shock)
    left_rho, left_count = plateau(x, rho, x_tail, x_contact)
    left_p, _ = plateau(x, p, x_tail, x_contact)

    # The shock: first downward crossing of the level right of the middle of the plateau.
    level = 0.5 * (post_rho + right[0])
    start = 0.5 * (x_contact + x_shock)
    xs, rs = centres[filled], rho_bin[filled]
    measured = float("nan")
    for i in np.nonzero(xs > start)[0][:-1]:
        if rs[i] >= level > rs[i + 1]:
            measured = float(xs[i] + (rs[i] - level) * (xs[i + 1] - xs[i]) / (rs[i] - rs[i + 1]))
            break
    near = np.abs(x - measured) < dx
    h_shock = float(np.mean(h[near])) if near.any() else float("nan")

    return {
        "problem": "sod",
        "snapshot": snap.path.name,
        "time": t,
        "gamma": snap.gamma,
        "n": 1.0 / dx,
        "particles": int(len(x)),
        "x0": x0,
        "bin_width": dx,
        "bins_used": int(filled.sum()),
        "l1_density": l1,
        "post_shock": {
            "density": post_rho, "density_exact": exact.rho_star_r,
            "density_error": post_rho / exact.rho_star_r - 1.0,
            "pressure": post_p, "pressure_exact": exact.p_star,
            "pressure_error": post_p / exact.p_star - 1.0,
            "particles": post_count,
        },
        "left_star": {
            "density": left_rho, "density_exact": exact.rho_star_l,
            "density_error": left_rho / exact.rho_star_l - 1.0,
            "pressure": left_p, "pressure_exact": exact.p_star,
            "pressure_error": left_p / exact.p_star - 1.0,
            "particles": left_count,
        },
        "shock_level": level,
        "shock_position": measured,
        "shock_position_exact": x_shock,
        "shock_offset": measured - x_shock,
        "shock_smoothing_length": h_shock,
        "shock_offset_over_h": (measured - x_shock) / h_shock,
    }


def plot(output_dir, snapshot, png):
    import matplotlib.pyplot as plt

    snap = read_snapshot(output_dir, snapshot)
    exact, x0, dx, _, _ = setup(snap)
    t = snap.time
    x = snap.gas["Coordinates"][:, 0]
    sel = np.abs(x - x0) < HALF_WIDTH + 0.1
    xe = np.linspace(x0 - HALF_WIDTH - 0.1, x0 + HALF_WIDTH + 0.1, 4001)
    rho_e, u_e, p_e = exact.at(xe, t, x0)
    panels = [
        ("density", snap.gas["Density"], rho_e),
        ("velocity $v_x$", snap.gas["Velocities"][:, 0], u_e),
        ("pressure", snap.pressure, p_e),
        ("entropy $P/\\rho^\\gamma$", snap.entropy, p_e / rho_e ** exact.gamma),
    ]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for ax, (label, values, curve) in zip(axes.flat, panels):
        ax.plot(x[sel], values[sel], ".", ms=1.0, color="C0", alpha=0.5, rasterized=True,
                label="particles")
        ax.plot(xe, curve, "-", color="C3", lw=1.0, label="exact")
        ax.set_ylabel(label)
        ax.axvspan(x0 - HALF_WIDTH - 0.1, x0 - HALF_WIDTH, color="0.9")
        ax.axvspan(x0 + HALF_WIDTH, x0 + HALF_WIDTH + 0.1, color="0.9")
        ax.set_xlim(xe[0], xe[-1])
    for ax in axes[1]:
        ax.set_xlabel("x")
    axes[0, 0].legend(loc="upper right", markerscale=8)
    fig.suptitle(f"Sod tube, n = {1 / dx:g}, {len(x)} particles, t = {t:g} "
                 f"(gamma = {exact.gamma:.4g})")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(__doc__.split("\n\n")[0], analyse, plot))
