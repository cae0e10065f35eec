#!/usr/bin/python3
"""An independent, brute-force Gadget-2 SPH in numpy: the equations of ../shared/PHYSICS.md
section 1 on one global step, for checking stardag's SPH on small problems.

    /usr/bin/python3 scripts/hydro/reference_sph.py IC.hdf5 OUT.hdf5 --end 0.01
        [--steps-from statistics.csv] [--gamma 1.6667] [--neighbours 48] [--alpha 0.8]
        [--courant 0.15] [--tolerance 1e-4]

It shares no code with stardag: neighbours come from scipy's k-d tree, every sum is a
numpy reduction over explicit pair lists, and the smoothing lengths are found by a Newton
iteration on the kernel mass of its own. What it computes, for gas in a periodic box (cubic or
rectangular), all particles on one step:
  - density rho_i = sum_j m_j W(r_ij, h_i) with (4 pi / 3) h_i^3 rho_i = N_sph m_i (relative
    tolerance --tolerance), the grad-h factors f_i and the Balsara factors from the same pairs;
  - the entropy equation of motion with grad-h terms, Gadget-2's signal-velocity viscosity
    with the Balsara switch, dA/dt from the viscosity;
  - kick-drift-kick leapfrog, the entropies kicked with the velocities, forces at the end of
    the drift from velocities and entropies predicted to that time;
  - the step: 2 C h_i / max_j v_sig,ij minimised over particles and rounded down to a power-
    of-two fraction of --end that divides the elapsed time, as stardag's time line does; or,
    with --steps-from, exactly the dt column of a stardag statistics.csv (so that both runs
    take the same steps and differ only by rounding and the smoothing-length tolerance).
The IC's InternalEnergy is turned into entropy with the IC's own SPH density, as stardag does.
The output holds Coordinates, Velocities, Density, InternalEnergy, SmoothingLength, Masses and
ParticleIDs, with Header/Time and the IC's /Parameters, like a stardag snapshot, so that the
analysis scripts of this folder read it.
"""
import argparse
import sys

import h5py
import numpy as np
from scipy.spatial import cKDTree

SEARCH_MARGIN = 1.25  # candidate radius over the present h while h is being solved for


def kernel(q):
    """w(q) and dw/dq of the cubic spline with compact support, W = w(r/h) / h^3."""
    w = np.zeros_like(q)
    dw = np.zeros_like(q)
    inner = q < 0.5
    outer = (q >= 0.5) & (q < 1.0)
    qi, qo = q[inner], q[outer]
    w[inner] = 1.0 - 6.0 * qi ** 2 + 6.0 * qi ** 3
    dw[inner] = -12.0 * qi + 18.0 * qi ** 2
    w[outer] = 2.0 * (1.0 - qo) ** 3
    dw[outer] = -6.0 * (1.0 - qo) ** 2
    return 8.0 / np.pi * w, 8.0 / np.pi * dw


class ReferenceSPH:
    def __init__(self, x, v, m, u, h, box, args):
        self.x, self.v, self.m, self.h = x.copy(), v.copy(), m.copy(), h.copy()
        self.box = np.asarray(box, dtype=float)
        self.n = len(x)
        self.gamma, self.neighbours, self.alpha = args.gamma, args.neighbours, args.alpha
        self.courant, self.tolerance = args.courant, args.tolerance
        self.solve_density(self.v)
        self.entropy = u * (self.gamma - 1.0) / self.rho ** (self.gamma - 1.0)

    def separations(self, i, j):
        d = self.x[i] - self.x[j]
        return d - self.box * np.round(d / self.box)

    def gather_pairs(self, radius):
        """(i, j) with |x_i - x_j| < radius_i, i itself included."""
        tree = cKDTree(self.x, boxsize=self.box)
        lists = tree.query_ball_point(self.x, r=radius, return_sorted=False)
        counts = np.fromiter((len(l) for l in lists), int, self.n)
        i = np.repeat(np.arange(self.n), counts)
        j = np.fromiter((k for l in lists for k in l), int, counts.sum())
        return i, j

    def kernel_sums(self, i, j, h):
        d = self.separations(i, j)
        r = np.sqrt((d ** 2).sum(axis=1))
        hi = h[i]
        q = r / hi
        w, dw = kernel(q)
        rho = np.bincount(i, self.m[j] * w / hi ** 3, self.n)
        drho_dh = np.bincount(i, self.m[j] * (-3.0 * w - q * dw) / hi ** 4, self.n)
        return rho, drho_dh

    def solve_density(self, velocity):
        """h_i from the kernel-mass condition, then rho, f and the Balsara inputs."""
        h = self.h.copy()
        target = self.neighbours * self.m
        lower = np.zeros(self.n)
        upper = np.full(self.n, np.inf)
        reach = SEARCH_MARGIN * h
        i, j = self.gather_pairs(reach)
        for _ in range(100):
            rho, drho_dh = self.kernel_sums(i, j, h)
            mass = 4.0 * np.pi / 3.0 * h ** 3 * rho
            residual = mass - target
            done = np.abs(residual) <= self.tolerance * target
            if done.all():
                break
            lower = np.where(residual < 0, np.maximum(lower, h), lower)
            upper = np.where(residual > 0, np.minimum(upper, h), upper)
            slope = 4.0 * np.pi * h ** 2 * rho + 4.0 * np.pi / 3.0 * h ** 3 * drho_dh
            newton = h - residual / slope
            # Bisection whenever Newton leaves the bracket (or has no bracket yet above).
            fallback = np.where(np.isfinite(upper), 0.5 * (lower + upper), 1.26 * h)
            bad = ~np.isfinite(newton) | (newton <= lower) | (newton >= upper)
            h = np.where(done, h, np.where(bad, fallback, newton))
            if (h > reach).any():
                reach = np.maximum(reach, SEARCH_MARGIN * h)
                i, j = self.gather_pairs(reach)
        else:
            sys.exit("reference_sph: smoothing lengths did not converge")
        # The last loop's sums are those at the converged h (pairs beyond h add zeros).
        self.h, self.rho = h, rho
        self.f = 1.0 / (1.0 + h / (3.0 * rho) * drho_dh)
        d = self.separations(i, j)
        r = np.sqrt((d ** 2).sum(axis=1))
        # div v and curl v with the density loop's gradient of W(h_i), weights m_j / rho_i.
        dv = velocity[i] - velocity[j]
        gradient = (self.m[j] * kernel(r / h[i])[1] / h[i] ** 4 / np.maximum(r, 1e-300))[:, None] * d
        self.div_v = -np.bincount(i, (dv * gradient).sum(axis=1), self.n) / self.rho
        curl = np.cross(dv, gradient)
        self.curl_v = np.sqrt(sum(np.bincount(i, curl[:, k], self.n) ** 2
                                  for k in range(3))) / self.rho

    def accelerations(self, velocity, entropy):
        """a_i, dA_i/dt and each particle's Courant step at the present positions."""
        self.solve_density(velocity)
        g, rho, h, f = self.gamma, self.rho, self.h, self.f
        pressure = entropy * rho ** g
        c = np.sqrt(g * pressure / rho)
        balsara = np.abs(self.div_v) / (np.abs(self.div_v) + self.curl_v + 1e-4 * c / h)
        # Pairs within the larger of the two supports.
        i, j = self.gather_pairs(h)
        key = np.unique(np.concatenate([i * self.n + j, j * self.n + i]))
        i, j = key // self.n, key % self.n
        distinct = i != j
        i, j = i[distinct], j[distinct]
        d = self.separations(i, j)
        r = np.sqrt((d ** 2).sum(axis=1))
        dw_i = kernel(r / h[i])[1] / h[i] ** 4
        dw_j = kernel(r / h[j])[1] / h[j] ** 4
        dv = velocity[i] - velocity[j]
        approach = (dv * d).sum(axis=1) / r
        mu = np.minimum(approach, 0.0)
        v_sig = c[i] + c[j] - 3.0 * mu
        viscosity = (0.5 * self.alpha * v_sig * (-mu) * 0.5 * (balsara[i] + balsara[j])
                     / (0.5 * (rho[i] + rho[j])))
        mean_dw = 0.5 * (dw_i + dw_j)
        radial = (f[i] * pressure[i] / rho[i] ** 2 * dw_i + f[j] * pressure[j] / rho[j] ** 2 * dw_j
                  + viscosity * mean_dw)
        acc = -np.stack([np.bincount(i, self.m[j] * radial * d[:, k] / r, self.n)
                         for k in range(3)], axis=1)
        dentropy = ((g - 1.0) / (2.0 * rho ** (g - 1.0))
                    * np.bincount(i, self.m[j] * viscosity * mean_dw * approach, self.n))
        max_signal = np.zeros(self.n)
        np.maximum.at(max_signal, i, v_sig)
        return acc, dentropy, 2.0 * self.courant * h / max_signal

    def energy(self, velocity, entropy):
        kinetic = 0.5 * (self.m * (velocity ** 2).sum(axis=1)).sum()
        thermal = (self.m * entropy * self.rho ** (self.gamma - 1.0) / (self.gamma - 1.0)).sum()
        return kinetic + thermal


def read_ic(path):
    with h5py.File(path, "r") as f:
        gas = f["PartType0"]
        box = np.atleast_1d(f["Header"].attrs["BoxSize"]).astype(float)
        box = np.resize(box, 3)
        n = gas["Coordinates"].shape[0]
        masses = gas["Masses"][:] if "Masses" in gas else np.full(
            n, f["Header"].attrs["MassTable"][0])
        return (gas["Coordinates"][:].astype(float), gas["Velocities"][:].astype(float),
                masses.astype(float), gas["InternalEnergy"][:].astype(float),
                gas["SmoothingLength"][:].astype(float), gas["ParticleIDs"][:], box)


def schedule_from(statistics):
    """The dt column of a stardag statistics.csv (the row of step 0 has dt = 0)."""
    data = np.genfromtxt(statistics, delimiter=",", names=True)
    return [dt for dt in np.atleast_1d(data["dt"]) if dt > 0]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ic")
    parser.add_argument("output")
    parser.add_argument("--end", type=float, required=True)
    parser.add_argument("--steps-from", help="take the steps of this stardag statistics.csv")
    parser.add_argument("--gamma", type=float, default=5.0 / 3.0)
    parser.add_argument("--neighbours", type=float, default=48.0)
    parser.add_argument("--alpha", type=float, default=0.8)
    parser.add_argument("--courant", type=float, default=0.15)
    parser.add_argument("--tolerance", type=float, default=1e-4)
    args = parser.parse_args(argv)

    x, v, m, u, h, ids, box = read_ic(args.ic)
    sph = ReferenceSPH(x, v, m, u, h, box, args)
    entropy = sph.entropy
    acc, dentropy, steps = sph.accelerations(sph.v, entropy)
    energy0 = sph.energy(sph.v, entropy)
    schedule = schedule_from(args.steps_from) if args.steps_from else None
    t, count = 0.0, 0
    while t < args.end * (1.0 - 1e-12):
        if schedule is not None:
            if count == len(schedule):
                sys.exit("reference_sph: the schedule ends before --end")
            dt = schedule[count]
        else:
            dt = args.end
            while dt > steps.min() or abs(t / dt - round(t / dt)) > 1e-6:
                dt *= 0.5
        half_v = sph.v + 0.5 * dt * acc
        half_a = entropy + 0.5 * dt * dentropy
        sph.x = np.mod(sph.x + dt * half_v, box)
        sph.x[sph.x >= box] -= np.broadcast_to(box, sph.x.shape)[sph.x >= box]
        acc, dentropy, steps = sph.accelerations(half_v + 0.5 * dt * acc,
                                                 half_a + 0.5 * dt * dentropy)
        sph.v = half_v + 0.5 * dt * acc
        entropy = half_a + 0.5 * dt * dentropy
        t += dt
        count += 1
    # rho and h are those of the last force evaluation, at the final positions.
    print(f"reference_sph: {count} steps to t = {t:.6g}, "
          f"dE/E = {sph.energy(sph.v, entropy) / energy0 - 1.0:+.3e}")
    with h5py.File(args.output, "w") as f:
        header = f.create_group("Header")
        header.attrs["Time"] = t
        header.attrs["BoxSize"] = box
        header.attrs["NumPart_ThisFile"] = np.array([sph.n, 0, 0, 0, 0, 0], dtype=np.uint32)
        gas = f.create_group("PartType0")
        gas["Coordinates"] = sph.x
        gas["Velocities"] = sph.v
        gas["Density"] = sph.rho
        gas["InternalEnergy"] = entropy * sph.rho ** (sph.gamma - 1.0) / (sph.gamma - 1.0)
        gas["SmoothingLength"] = sph.h
        gas["Masses"] = sph.m
        gas["ParticleIDs"] = ids
        with h5py.File(args.ic, "r") as ic:
            if "Parameters" in ic:  # the run's settings, for the analysis scripts
                ic.copy("Parameters", f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
