#!/usr/bin/python3
"""How much pressure Gadget-2's SPH Lagrangian gives a cubic lattice deformed as in the Sod tube.

    /usr/bin/python3 scripts/hydro/lattice_response.py [--neighbours 48 64 100] [--gamma 1.667]

The entropy-conserving equations of motion (Springel & Hernquist 2002) follow from the
Lagrangian L = sum m v^2 / 2 - sum m A rho_i^(gamma - 1) / (gamma - 1), with rho_i the kernel
sum at the h_i that holds the neighbour mass. The force on a block of gas across a plane is
therefore -dU/dV of its thermal energy, and the pressure the equations of motion carry along
an axis is P times the response -d ln rho_SPH / d ln L_axis of the SPH density to stretching
that axis (1 for a continuum). This script evaluates that response on the infinite lattices a
Sod tube started on lattices (spacing d left, 2d right) deforms into at t > 0: the left
lattice stretched along x to the left star density, the right one compressed along x to the
post-shock density (the exact star states of the Riemann problem). Any code with this
Lagrangian (Gadget-2, SWIFT's Gadget-2 SPH, stardag) shares the numbers; they are a property
of the kernel and the neighbour number, not of an implementation.

A response below 1 on the left means the stretched gas pushes on the contact with less than
its pressure, so the tube settles with a pressure jump there (docs/hydro.md, known limitations).
A disordered start (a glass) has particles at every offset along x and no such deficit.
"""
import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reference_sph import kernel  # noqa: E402
from snapshot import exact_module  # noqa: E402

RiemannSolution = exact_module("riemann").RiemannSolution

LATTICE_REACH = 8  # lattice points per side summed: beyond every kernel considered here
STRAIN = 1e-4  # relative stretch of the central difference


def lattice_density(spacing, neighbours):
    """SPH density (unit masses) of a lattice with spacings (x, y, z), and its h."""
    k = np.arange(-LATTICE_REACH, LATTICE_REACH + 1)
    x, y, z = np.meshgrid(k * spacing[0], k * spacing[1], k * spacing[2], indexing="ij")
    r = np.sqrt(x ** 2 + y ** 2 + z ** 2).ravel()

    def density(h):
        return kernel(r / h)[0].sum() / h ** 3

    h = brentq(lambda h: 4.0 * np.pi / 3.0 * h ** 3 * density(h) - neighbours,
               0.5 * min(spacing), 0.9 * LATTICE_REACH * min(spacing))
    return density(h), h


def response(spacing, neighbours, axis):
    """-d ln rho_SPH / d ln L_axis, h solved again at each stretch."""
    logs = []
    for sign in (1.0, -1.0):
        stretched = list(spacing)
        stretched[axis] *= 1.0 + sign * STRAIN
        logs.append(np.log(lattice_density(stretched, neighbours)[0]))
    return -(logs[0] - logs[1]) / (2.0 * STRAIN)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--neighbours", type=float, nargs="+", default=[48.0, 64.0, 100.0])
    parser.add_argument("--gamma", type=float, default=5.0 / 3.0)
    args = parser.parse_args(argv)
    sod = RiemannSolution((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), args.gamma)
    states = {
        # The left lattice (spacing 1) at the left star density, stretched along x only.
        "left star": (1.0 / sod.rho_star_l, 1.0, 1.0),
        # The right lattice (spacing 2) compressed along x to the post-shock density.
        "post-shock": (2.0 * 0.125 / sod.rho_star_r, 2.0, 2.0),
    }
    print(f"Sod, gamma = {args.gamma:.4f}: left star rho = {sod.rho_star_l:.4f}, "
          f"post-shock rho = {sod.rho_star_r:.4f}, p* = {sod.p_star:.4f}")
    print("neighbours  state       x spacing / h  x response  y response  rho_SPH / rho")
    for n in args.neighbours:
        responses = {}
        for name, spacing in states.items():
            rho, h = lattice_density(spacing, n)
            exact = 1.0 / np.prod(spacing)
            responses[name] = response(spacing, n, 0)
            print(f"{n:10.0f}  {name:10s}  {spacing[0] / h:13.3f}  {responses[name]:10.3f}"
                  f"  {response(spacing, n, 1):10.3f}  {rho / exact:13.4f}")
        ratio = responses["post-shock"] / responses["left star"]
        print(f"{'':10s}  steady contact: P_left / P_right = {ratio:.2f} (exact 1)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
