#!/usr/bin/python3
"""Sedov-Taylor blast (ics.generator: sedov; configs/sedov.yaml) against the exact solution.

    /usr/bin/python3 scripts/hydro/sedov.py OUTPUT_DIR [--snapshot N] [--png sedov.png]

The generator (src/ics/sedov.cpp) puts the lattice at i/n of the periodic unit box and the
blast on the lattice point (0.5, 0.5, 0.5) and its nearest shells, so radii are measured
from the box centre (nearest periodic image). E = ics.energy, rho0 = ics.density, gamma =
hydro.gamma. The exact shock radius is R = beta (E t^2 / rho0)^(1/5), beta from
SedovSolution (1.15167 for gamma = 5/3).

Particles are binned in r with bins of half the lattice spacing, 0.5 / n; a bin's density is
the mean SPH density of its particles (empty bins, near the centre, are left out).

Figures (printed as one JSON object):
  peak_radius           centre of the bin of highest binned density
  peak_radius_fit       the same refined by a parabola through that bin and its neighbours
  peak_radius_error     peak_radius / R - 1 (and peak_radius_fit_error)
  peak_density          the highest binned density (exact: (gamma+1)/(gamma-1) rho0 = 4)
  peak_radius_fixed_bins, peak_radius_fixed_bins_error
                        the peak with bins of fixed width 0.01 from r = 0, as SWIFT's
                        SedovBlast_3D/plotSolution.py bins (its 3.6% at 64^3 is the bin
                        centred on 0.335); resolution 3% of R at t = 0.05
  l1_density            mean over bins inside 1.5 R of |rho_bin - rho_exact|, the exact
                        profile averaged over each bin (volume-weighted)
  energy                from statistics.csv: E(0), E at the snapshot and at the end, and
                        |E(t) - E(0)| / E(0), its maximum over the run and at the end; the
                        maximum also over the synchronised rows alone (every particle
                        active: on the other rows the inactive particles' energies are
                        first-order predictions)
  smoothing_length_at_peak   mean h of the particles in the peak bin
  directional_peaks     the peak radius error of the particles near the lattice axes (largest
                        direction cosine > 0.95) and near the body diagonals (< 0.62): on a
                        lattice the blast is not spherical, and the spherical bins average
                        the two
As a module: figures = analyse(output_dir, snapshot=None); plot(output_dir, snapshot, png).
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from snapshot import bin_means, exact_module, main, read_snapshot, read_statistics  # noqa: E402

SedovSolution = exact_module("sedov").SedovSolution

CENTRE = (0.5, 0.5, 0.5)
SUBSAMPLES = 32
FIXED_BIN_WIDTH = 0.01  # SWIFT's example analysis bins r in [0, 0.49] by 0.01


def setup(snap):
    energy = float(snap.param("ics.energy", 1.0))
    rho0 = float(snap.param("ics.density", 1.0))
    n = snap.param("ics.n")
    if n is None:
        n = (rho0 / float(np.median(snap.gas["Masses"]))) ** (1.0 / 3.0)
    return SedovSolution(snap.gamma), energy, rho0, float(n)


def radial(snap):
    d = snap.offsets(CENTRE)
    r = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        v_r = np.where(r > 0, (snap.gas["Velocities"] * d).sum(axis=1) / np.maximum(r, 1e-300),
                       0.0)
    return r, v_r


def exact_shell_average(exact, edges, t, energy, rho0):
    """The exact density averaged over each spherical shell (weight r^2)."""
    frac = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES
    r = edges[:-1, None] + (edges[1:] - edges[:-1])[:, None] * frac[None, :]
    rho, _, _ = exact.profile(r.ravel(), t, energy, rho0)
    weight = r ** 2
    return (rho.reshape(r.shape) * weight).sum(1) / weight.sum(1)


def energy_figures(output_dir, t_snap):
    stats = read_statistics(output_dir)
    e = stats["e_tot"]
    e0 = e[0]
    change = np.abs(e - e0) / abs(e0)
    at = int(np.argmin(np.abs(stats["time"] - t_snap)))
    synced = stats["active"] == stats["active"].max()
    return {
        "e_tot_start": e0, "e_tot_snapshot": e[at], "e_tot_end": e[-1],
        "max_relative_change": float(change.max()),
        "time_of_max_change": float(stats["time"][int(np.argmax(change))]),
        "max_relative_change_synchronised": float(change[synced].max()),
        "synchronised_rows": int(synced.sum()),
        "relative_change_at_snapshot": float(change[at]),
        "relative_change_end": float(change[-1]),
        "end_time": float(stats["time"][-1]),
        "steps": int(len(e) - 1),
    }


def analyse(output_dir, snapshot=None):
    snap = read_snapshot(output_dir, snapshot)
    t = snap.time
    if not t > 0.0:
        raise ValueError(f"{snap.path}: the blast needs t > 0 (Time = {t})")
    exact, energy, rho0, n = setup(snap)
    R = exact.shock_radius(t, energy, rho0)
    r, _ = radial(snap)
    rho = snap.gas["Density"]
    h = snap.gas["SmoothingLength"]

    width = 0.5 / n
    edges = np.arange(0.0, 0.5 + 0.5 * width, width)
    centres = 0.5 * (edges[1:] + edges[:-1])
    rho_bin, counts = bin_means(r, rho, edges)
    filled = counts > 0
    k = int(np.nanargmax(rho_bin))
    peak = centres[k]
    # Parabola through the peak bin and its nearest filled neighbours on either side.
    fit = peak
    idx = np.nonzero(filled)[0]
    pos = int(np.searchsorted(idx, k))
    if 0 < pos < len(idx) - 1:
        xs = centres[idx[pos - 1:pos + 2]]
        ys = rho_bin[idx[pos - 1:pos + 2]]
        a, b, _ = np.polyfit(xs, ys, 2)
        if a < 0:
            fit = float(np.clip(-b / (2 * a), xs[0], xs[-1]))
    in_peak = (r >= edges[k]) & (r < edges[k + 1])
    fixed_edges = np.arange(0.0, 0.5, FIXED_BIN_WIDTH)
    fixed_rho, _ = bin_means(r, rho, fixed_edges)
    fixed_peak = float(0.5 * (fixed_edges[:-1] + fixed_edges[1:])[int(np.nanargmax(fixed_rho))])

    directional = {}
    cosine = np.abs(snap.offsets(CENTRE)).max(axis=1) / np.maximum(r, 1e-300)
    for name, near in (("axes", cosine > 0.95), ("diagonals", cosine < 0.62)):
        rho_dir, _ = bin_means(r[near], rho[near], edges)
        if np.any(np.isfinite(rho_dir)):
            directional[name] = float(centres[int(np.nanargmax(rho_dir))] / R - 1.0)

    inner = filled & (edges[1:] <= 1.5 * R)
    rho_exact = exact_shell_average(exact, edges, t, energy, rho0)
    l1 = float(np.mean(np.abs(rho_bin[inner] - rho_exact[inner])))

    figures = {
        "problem": "sedov",
        "snapshot": snap.path.name,
        "time": t,
        "gamma": snap.gamma,
        "beta": exact.beta,
        "n": n,
        "particles": int(len(r)),
        "bin_width": width,
        "shock_radius_exact": R,
        "peak_radius": float(peak),
        "peak_radius_error": float(peak / R - 1.0),
        "peak_radius_fit": float(fit),
        "peak_radius_fit_error": float(fit / R - 1.0),
        "peak_radius_fixed_bins": fixed_peak,
        "peak_radius_fixed_bins_error": fixed_peak / R - 1.0,
        "peak_density": float(rho_bin[k]),
        "peak_density_exact": exact.post_shock(t, energy, rho0)[0],
        "smoothing_length_at_peak": float(np.mean(h[in_peak])),
        "l1_density": l1,
        "l1_bins": int(inner.sum()),
        "directional_peaks": directional,
    }
    try:
        figures["energy"] = energy_figures(output_dir, t)
    except (OSError, ValueError) as e:
        figures["energy"] = {"error": str(e)}
    return figures


def plot(output_dir, snapshot, png):
    import matplotlib.pyplot as plt

    snap = read_snapshot(output_dir, snapshot)
    exact, energy, rho0, n = setup(snap)
    t = snap.time
    R = exact.shock_radius(t, energy, rho0)
    r, v_r = radial(snap)
    re = np.linspace(0.0, min(0.5, 1.6 * R), 2001)[1:]
    rho_e, v_e, p_e = exact.profile(re, t, energy, rho0)
    sel = r < re[-1]
    panels = [("density", snap.gas["Density"], rho_e),
              ("radial velocity", v_r, v_e),
              ("pressure", snap.pressure, p_e)]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (label, values, curve) in zip(axes, panels):
        ax.plot(r[sel], values[sel], ".", ms=0.8, color="C0", alpha=0.4, rasterized=True,
                label="particles")
        ax.plot(re, curve, "-", color="C3", lw=1.2, label="exact")
        ax.axvline(R, color="0.6", lw=0.6, ls=":")
        ax.set_xlabel("r")
        ax.set_ylabel(label)
        ax.set_xlim(0, re[-1])
    width = 0.5 / n
    edges = np.arange(0.0, re[-1] + 0.5 * width, width)
    binned, counts = bin_means(r, snap.gas["Density"], edges)
    filled = counts > 0
    axes[0].plot(0.5 * (edges[1:] + edges[:-1])[filled], binned[filled], "-", color="k", lw=0.8,
                 label="binned (width 0.5/n)")
    axes[0].legend(loc="upper left", markerscale=8)
    fig.suptitle(f"Sedov blast, {len(r)} particles (n = {n:g}), t = {t:g}, "
                 f"exact R = {R:.4f}")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(__doc__.split("\n\n")[0], analyse, plot))
