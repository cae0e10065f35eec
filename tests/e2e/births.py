"""Births (docs/engine.md, "Births") with the example spawning module (src/modules/
example_spawning) on a small Sedov blast, gravity off (hydro-only runs are bitwise the same on
any number of ranks).  Usage: births.py CASE
  ids      IDs unique on 1, 2 and 3 ranks and 1 and 2 threads; every star is an IC gas
           particle converted whole or child_id(parent, n) = parent + n 2^40 of an IC gas ID,
           its spawns numbered 1, 2, ... without gaps
  threads  byte-identical snapshots with 1 and 2 threads
  ranks    the same stars (IDs, positions, velocities, masses bitwise) and gas on 1, 2 and 3
           ranks, the domains re-cut at every rebuild (the stars migrate with the gas)
  mass     total mass conserved to rounding (snapshots and statistics.csv)"""
import filecmp
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from harness import SOURCE, STARDAG, check, cleanup, run, workdir

MPIEXEC = os.environ.get("MPIEXEC", "mpirun")
SETS = ["ics.n=10", "time.end=0.006", "output.times=[0.003,0.005]", "tasks.cell_max_particles=64",
        "example_spawning.enabled=true", "example_spawning.probability=0.02",
        "example_spawning.mass_fraction=0.3", "output.directory=out"]
CHILD = 2**40


def stardag(cwd, ranks=1, threads=1, extra=()):
    """A run in cwd (the same relative output directory everywhere); returns cwd/out."""
    Path(cwd).mkdir(parents=True, exist_ok=True)
    args = ["run", SOURCE / "configs" / "sedov.yaml", "--threads", threads]
    for s in SETS + list(extra):
        args += ["--set", s]
    if ranks == 1:
        code, out, err = run(args, cwd, timeout=100)
    else:
        proc = subprocess.run([MPIEXEC, "--oversubscribe", "--allow-run-as-root", "-np",
                               str(ranks), STARDAG, *map(str, args)], cwd=cwd,
                              capture_output=True, text=True, timeout=100)
        code, out, err = proc.returncode, proc.stdout, proc.stderr
    check(code == 0, f"{ranks} ranks x {threads} threads failed: {err[-2000:]}")
    (Path(cwd) / "stdout.txt").write_text(out)
    return Path(cwd) / "out"


def load(snapshot):
    with h5py.File(snapshot, "r") as f:
        out = {}
        for part in ("PartType0", "PartType4"):
            if part in f:
                g = f[part]
                out[part] = {k: g[k][...] for k in g}
        return out


def by_id(group):
    order = np.argsort(group["ParticleIDs"], kind="stable")
    return {k: v[order] for k, v in group.items()}


def last(out):
    return sorted(out.glob("snapshot_*.hdf5"))[-1]


def check_ids(out, ic_ids, label):
    data = load(last(out))
    check("PartType4" in data, f"{label}: no stars were born")
    gas = data["PartType0"]["ParticleIDs"].astype(np.uint64)
    stars = data["PartType4"]["ParticleIDs"].astype(np.uint64)
    every = np.concatenate([gas, stars])
    check(len(np.unique(every)) == len(every), f"{label}: IDs not unique")
    parent, n = stars % np.uint64(CHILD), stars // np.uint64(CHILD)
    check(np.all(np.isin(parent, ic_ids)), f"{label}: a star's parent is not an IC gas ID")
    check(np.all(n < 2**23), f"{label}: spawn number out of range")
    converted = stars[n == 0]
    check(not np.any(np.isin(converted, gas)), f"{label}: a converted parent is still gas")
    for p in np.unique(parent[n > 0]):
        spawns = np.sort(n[(parent == p) & (n > 0)])
        check(np.array_equal(spawns, np.arange(1, len(spawns) + 1)),
              f"{label}: parent {p} has spawns {spawns}")
    return len(stars), int(np.sum(n > 0)), len(converted)


def case_ids(cwd):
    ic_ids = None
    for ranks, threads in ((1, 1), (1, 2), (2, 1), (3, 1)):
        out = stardag(cwd / f"{ranks}x{threads}", ranks, threads)
        if ic_ids is None:
            ic_ids = load(sorted(out.glob("snapshot_*.hdf5"))[0])["PartType0"]["ParticleIDs"]
            ic_ids = ic_ids.astype(np.uint64)
            check(np.all(ic_ids < CHILD), "IC IDs not below 2^40")
        stars, children, converted = check_ids(out, ic_ids, f"{ranks}x{threads}")
        print(f"ok: {ranks} ranks x {threads} threads: {stars} stars ({children} children, "
              f"{converted} converted), IDs unique and child_id(parent, n)")


def case_threads(cwd):
    outs = [stardag(cwd / f"t{threads}", 1, threads) for threads in (1, 2)]
    names = sorted(p.name for p in outs[0].glob("snapshot_*.hdf5"))
    check(len(names) >= 3, f"only {names}")
    for name in names:
        check(filecmp.cmp(outs[0] / name, outs[1] / name, shallow=False),
              f"{name} differs between 1 and 2 threads")
    stars = load(outs[0] / names[-1]).get("PartType4", {}).get("ParticleIDs", [])
    check(len(stars) > 0, "no stars were born")
    print(f"ok: {len(names)} snapshots byte-identical with 1 and 2 threads ({len(stars)} stars)")


def case_ranks(cwd):
    # Domains re-cut at almost every rebuild: the children migrate with everyone else.
    recut = ["domain.imbalance_threshold=1.0001"]
    runs = {ranks: stardag(cwd / f"r{ranks}", ranks, 1, recut if ranks > 1 else ())
            for ranks in (1, 2, 3)}
    names = sorted(p.name for p in runs[1].glob("snapshot_*.hdf5"))
    for name in names:
        ref = load(runs[1] / name)
        for ranks in (2, 3):
            other = load(runs[ranks] / name)
            check(sorted(ref) == sorted(other), f"{name}: groups {sorted(ref)} vs {sorted(other)}")
            for part in ref:
                a, b = by_id(ref[part]), by_id(other[part])
                for key in ("ParticleIDs", "Coordinates", "Velocities", "Masses"):
                    check(a[key].shape == b[key].shape and
                          a[key].tobytes() == b[key].tobytes(),
                          f"{name} {part}/{key}: 1 rank and {ranks} ranks differ")
    stars = load(runs[1] / names[-1])["PartType4"]["ParticleIDs"]
    print(f"ok: {len(names)} snapshots: gas and {len(stars)} stars bitwise the same on 1, 2 "
          "and 3 ranks")
    # The 3-rank run cut new domains at rebuilds while stars existed.
    lines = (cwd / "r3" / "stdout.txt").read_text().splitlines()
    line = next((l for l in lines if l.startswith("domains:")), "")
    decompositions = int(line.split("rebuilds")[1].split(",")[1].split()[0]) if line else 0
    check(decompositions > 2, f"the domains were not re-cut: {line!r}")
    print(f"ok: 3 ranks: {line.strip()}")


def case_mass(cwd):
    out = stardag(cwd / "m", 2, 1)
    snapshots = sorted(out.glob("snapshot_*.hdf5"))
    total0 = None
    for snap in snapshots:
        data = load(snap)
        total = sum(float(np.sum(g["Masses"])) for g in data.values())
        total0 = total if total0 is None else total0
        check(abs(total - total0) <= 1e-14 * total0, f"{snap.name}: mass {total!r} vs {total0!r}")
    stars = load(snapshots[-1])["PartType4"]
    check(np.all(stars["InitialMass"] > 0) and np.all(stars["StellarFormationTime"] > 0),
          "stars without InitialMass or StellarFormationTime")
    # The module's own field (a column only runs with the module have): what each gas particle
    # gave to its children and what it keeps add up to its initial mass.
    gas = load(snapshots[-1])["PartType0"]
    check("ExampleSpawnedMass" in gas, "no ExampleSpawnedMass with the example module on")
    given, kept, initial = gas["ExampleSpawnedMass"], gas["Masses"], gas["InitialMass"]
    check(np.any(given > 0), "no gas particle gave mass to a child")
    worst_gas = float(np.max(np.abs(given + kept - initial) / initial))
    check(worst_gas <= 1e-14, f"gas: spawned + kept differs from InitialMass by {worst_gas:.3g}")
    plain = stardag(cwd / "plain", 1, 1, ["example_spawning.enabled=false"])
    check("ExampleSpawnedMass" not in load(last(plain))["PartType0"],
          "ExampleSpawnedMass written by a run without the example module")
    rows = [l.split(",") for l in (out / "statistics.csv").read_text().splitlines()]
    column = rows[0].index("mass")
    masses = [float(r[column]) for r in rows[1:]]
    worst = max(abs(m - masses[0]) for m in masses) / masses[0]
    check(worst <= 1e-14, f"statistics.csv mass varies by {worst:.3g}")
    # The module's statistics column: one birth recorded per star of the last snapshot (every
    # step's births are applied before the next snapshot; the last step's before the last).
    births = rows[0].index("example_births")
    recorded = sum(float(r[births]) for r in rows[1:])
    check(recorded == len(stars["Masses"]),
          f"statistics.csv example_births sum to {recorded}, the last snapshot has "
          f"{len(stars['Masses'])} stars")
    check("example_births" not in (plain / "statistics.csv").read_text().splitlines()[0],
          "a run without the example module has its statistics column")
    print(f"ok: mass conserved to {worst:.2g} (statistics.csv) over {len(masses)} steps and in "
          f"{len(snapshots)} snapshots; {len(stars['Masses'])} stars")


if __name__ == "__main__":
    name = sys.argv[1]
    cwd = workdir(name)
    globals()["case_" + name](cwd)
    cleanup(cwd)
