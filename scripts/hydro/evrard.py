#!/usr/bin/python3
"""Evrard collapse (ics.generator: evrard; configs/evrard.yaml): energies from statistics.csv.

    /usr/bin/python3 scripts/hydro/evrard.py OUTPUT_DIR [--snapshot N] [--png evrard.png]

G = M = R = 1, rho = M / (2 pi R^2 r), u = 0.05 G M / R, at rest, gravity on. The sphere
falls in, bounces near t ~ 1 (the thermal energy peaks) and settles (Evrard 1988; Springel
2005, fig. 11). At t = 0: E_kin = 0, E_therm = M u = 0.05 and, for the continuous 1/r
sphere, E_pot = -int G M(r) dM / r = -int_0^R G (M r^2/R^2)(2 M r / R^2) dr / r = -2/3
G M^2 / R. The lattice of N particles holds a little less binding energy (its particles
are not infinitely divisible); e_pot_direct_sum is the softened direct sum over the
particles of snapshot 0, the exact value for the discrete start.

Figures (printed as one JSON object):
  energies_start        e_kin, e_therm, e_pot, e_tot of the first row, with the expected
                        0, M u, -2/3 G M^2 / R, and the direct sum of the initial particles
  drift                 max over rows with t <= 3 of |E(t) - E(0)| / |E(0)|: over every row,
                        and over the synchronised rows (all particles active; on the others
                        the inactive particles' energies are first-order predictions)
  e_therm_peak_time     the time of the largest e_therm, and its value
--snapshot picks the snapshot whose particles give e_pot_direct_sum (default 0).
As a module: figures = analyse(output_dir, snapshot=None); plot(output_dir, snapshot, png).
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from snapshot import main, read_snapshot, read_statistics  # noqa: E402

DRIFT_UNTIL = 3.0


def spline_potential_energy(x, m, softening, G=1.0):
    """(1/2) sum_{i != j} of Gadget-2's spline-softened potential (h = 2.8 eps); O(N^2)."""
    h = 2.8 * softening
    block = max(16, int(2e6 // len(m)))  # rows per pass: about 50 MB of temporaries
    total = 0.0
    for start in range(0, len(m), block):
        d = x[start:start + block, None, :] - x[None, :, :]
        r = np.sqrt((d ** 2).sum(axis=2))
        u = r / h if h > 0 else np.full_like(r, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            inner = -2.8 + u * u * (5.333333333333 + u * u * (6.4 * u - 9.6))
            middle = (-3.2 + 0.066666666667 / u
                      + u * u * (10.666666666667 + u * (-16.0 + u * (9.6 - 2.133333333333 * u))))
            phi = np.where(u < 0.5, inner / h, np.where(u < 1.0, middle / h, -1.0 / r))
        rows = np.arange(start, min(start + block, len(m)))
        phi[rows - start, rows] = 0.0
        total += 0.5 * G * float((m[rows, None] * m[None, :] * phi).sum())
    return total


def analyse(output_dir, snapshot=None):
    stats = read_statistics(output_dir)
    snap = read_snapshot(output_dir, 0 if snapshot is None else snapshot)
    G = float(snap.param("units.gravitational_constant", 1.0))
    M = float(snap.param("ics.mass", 1.0))
    R = float(snap.param("ics.radius", 1.0))
    u = float(snap.param("ics.internal_energy", 0.05))
    eps = snap.param("gravity.softening_gas", snap.param("gravity.softening", 0.0))
    t, e = stats["time"], stats["e_tot"]
    e0 = e[0]
    window = t <= DRIFT_UNTIL + 1e-12
    change = np.abs(e - e0) / abs(e0)
    synced = stats["active"] == stats["active"].max()
    k = int(np.argmax(stats["e_therm"]))
    direct = spline_potential_energy(snap.gas["Coordinates"], snap.gas["Masses"], float(eps), G)
    return {
        "problem": "evrard",
        "particles": int(len(snap.gas["Masses"])),
        "end_time": float(t[-1]),
        "steps": int(len(t) - 1),
        "energies_start": {
            "e_kin": stats["e_kin"][0], "e_kin_expected": 0.0,
            "e_therm": stats["e_therm"][0], "e_therm_expected": M * u,
            "e_pot": stats["e_pot"][0], "e_pot_continuous": -2.0 / 3.0 * G * M * M / R,
            "e_pot_direct_sum": direct, "e_pot_direct_sum_snapshot": snap.path.name,
            "e_pot_error_vs_direct_sum": stats["e_pot"][0] / direct - 1.0,
            "e_pot_error_vs_continuous": stats["e_pot"][0] / (-2.0 / 3.0 * G * M * M / R) - 1.0,
            "e_tot": e0,
        },
        "drift": {
            "until": float(min(DRIFT_UNTIL, t[-1])),
            "max_all_rows": float(change[window].max()),
            "time_of_max_all_rows": float(t[window][np.argmax(change[window])]),
            "max_synchronised_rows": float(change[window & synced].max()),
            "synchronised_rows": int((window & synced).sum()),
            "rows": int(window.sum()),
            "end": float(change[-1]),
        },
        "e_therm_peak_time": float(t[k]),
        "e_therm_peak": float(stats["e_therm"][k]),
        "e_kin_peak_time": float(t[int(np.argmax(stats["e_kin"]))]),
        "e_pot_min": float(stats["e_pot"].min()),
        "e_pot_min_time": float(t[int(np.argmin(stats["e_pot"]))]),
    }


def plot(output_dir, snapshot, png):
    import matplotlib.pyplot as plt

    stats = read_statistics(output_dir)
    t = stats["time"]
    fig, (ax, axd) = plt.subplots(2, 1, figsize=(7, 7), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    for key, label, colour in (("e_kin", "kinetic", "C0"), ("e_therm", "thermal", "C3"),
                               ("e_pot", "potential", "C2"), ("e_tot", "total", "k")):
        ax.plot(t, stats[key], "-", color=colour, lw=1.2, label=label)
    ax.axhline(-2.0 / 3.0, color="C2", lw=0.6, ls=":", label="$-2/3$ (continuous sphere)")
    ax.set_ylabel("energy")
    ax.legend(loc="lower left", fontsize="small")
    e0 = stats["e_tot"][0]
    synced = stats["active"] == stats["active"].max()
    axd.plot(t, (stats["e_tot"] - e0) / abs(e0), "-", color="0.6", lw=0.8, label="every step")
    axd.plot(t[synced], (stats["e_tot"][synced] - e0) / abs(e0), ".-", color="k", ms=2, lw=0.8,
             label="synchronised steps")
    axd.set_ylabel("$(E - E_0) / |E_0|$")
    axd.set_xlabel("t")
    axd.legend(loc="best", fontsize="small")
    fig.suptitle(f"Evrard collapse: {int(stats['active'].max())} particles")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(__doc__.split("\n\n")[0], analyse, plot))
