"""The command line as a user meets it: help and version, every built-in problem from `ic`
to a finished run, and the outputs of a run (snapshot times, ballistic drift, statistics).
Usage: cli.py CASE"""
import csv
import re
import sys
from pathlib import Path

import h5py
import numpy as np
import yaml

from harness import SOURCE, check, cleanup, gadget_from_hdf5, make_ic, run, workdir, write

SMALL = {  # parameters that keep each problem to a few thousand particles
    "uniform": ["n=8"],
    "sod": ["n=32", "transverse_layers=6"],
    "sedov": ["n=12", "injection_particles=7"],
    "evrard": ["n=10"],
    "gresho": ["n=16"],
    "plummer": ["particles=500"],
}


def case_help_and_version(cwd):
    for args, expected in ((["--help"], ["run", "ic"]), (["run", "--help"], ["--threads", "--set"]),
                           (["ic", "--help"], ["sedov", "plummer", "injection_particles"])):
        code, out, err = run(args, cwd)
        check(code == 0, f"{args}: exit {code}: {err}")
        for word in expected:
            check(word in out, f"{args}: help lacks {word!r}")
    code, out, _ = run(["--version"], cwd)
    check(code == 0 and re.search(r"stardag \d+\.\d+\.\d+ \(git ([0-9a-f]{7,}|unknown)\)", out),
          f"--version printed {out!r}")
    code, out, err = run([], cwd)
    check(code != 0 and err.startswith("stardag: error:"), f"no subcommand: {code} {err!r}")
    print("ok: help, version, usage error")


def snapshot_count(path):
    with h5py.File(path, "r") as f:
        return int(np.sum(f["Header"].attrs["NumPart_Total"]))


def case_every_problem(cwd):
    for problem, params in SMALL.items():
        code, out, err = run(["ic", problem, *sum([["--set", p] for p in params], []), "-o",
                              f"{problem}.hdf5"], cwd)
        check(code == 0, f"ic {problem}: {err}")
        n_ic = snapshot_count(Path(cwd, f"{problem}.hdf5"))
        config = SOURCE / "configs" / f"{problem}.yaml"
        overrides = [f"ics.{p}" for p in params] + [f"output.directory=out-{problem}"]
        code, out, err = run(["run", config, "--threads", "1",
                              *sum([["--set", o] for o in overrides], [])], cwd)
        check(code == 0, f"run {config.name}: {err}")
        out_dir = Path(cwd, f"out-{problem}")
        first = out_dir / "snapshot_0000.hdf5"
        check(first.exists(), f"{problem}: no start snapshot")
        check(snapshot_count(first) == n_ic, f"{problem}: run and ic disagree on the particles")
        with h5py.File(first, "r") as f:
            params_group = f["Parameters"].attrs
            check(params_group["ics.generator"] in (problem, problem.encode()),
                  f"{problem}: /Parameters lacks ics.generator")
        used = yaml.safe_load((out_dir / "used_config.yaml").read_text())
        check(used["ics"]["generator"] == problem, f"{problem}: used_config.yaml")
        check(used["time"]["max_step"] > 0, f"{problem}: derived time.max_step not resolved")
        check(not list(out_dir.glob(".*partial")), f"{problem}: partial files left")
        print(f"ok: {problem}: {n_ic} particles, ic and run agree")


def case_outputs_and_statistics(cwd):
    cfg = write(Path(cwd, "plummer.yaml"), """
units: {length_cm: 1, mass_g: 1, velocity_cm_s: 1, gravitational_constant: 1}
ics: {generator: plummer, particles: 300, periodic: false}
time: {end: 0.5, max_step: 0.03}
gravity: {enabled: false}
output: {directory: out, times: [0.1, 0.25]}
""")
    code, out, err = run(["run", cfg, "--threads", "2"], cwd)
    check(code == 0, f"run failed: {err}")
    snaps = sorted(Path(cwd, "out").glob("snapshot_*.hdf5"))
    check([s.name for s in snaps] == [f"snapshot_{i:04d}.hdf5" for i in range(4)],
          f"snapshots: {[s.name for s in snaps]}")
    times = [h5py.File(s, "r")["Header"].attrs["Time"] for s in snaps]
    check(times == [0.0, 0.1, 0.25, 0.5], f"output times not hit exactly: {times}")

    def state(path):
        with h5py.File(path, "r") as f:
            g = f["PartType1"]
            order = np.argsort(g["ParticleIDs"][...])
            return g["Coordinates"][...][order], g["Velocities"][...][order]

    x0, v0 = state(snaps[0])
    for snap, t in zip(snaps[1:], times[1:]):
        x, v = state(snap)
        check(np.array_equal(v, v0), f"{snap.name}: velocities changed without forces")
        err_x = np.max(np.abs(x - (x0 + v0 * t)))
        check(err_x < 1e-12 * (1 + np.max(np.abs(x))), f"{snap.name}: drift error {err_x}")

    with open(Path(cwd, "out", "statistics.csv")) as f:
        rows = list(csv.DictReader(f))
    for column in ("step", "time", "e_kin", "e_therm", "e_pot", "e_tot", "mom_x", "mom_y",
                   "mom_z", "mass"):
        check(column in rows[0], f"statistics.csv lacks {column}")
    t = np.array([float(r["time"]) for r in rows])
    check(np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] == 0.5, "statistics times")
    for column in ("mass", "e_kin"):
        values = np.array([float(r[column]) for r in rows])
        check(np.allclose(values, values[0], rtol=1e-13, atol=0), f"{column} not conserved")
    check(abs(float(rows[0]["mass"]) - 1.0) < 1e-12, "total mass of the Plummer sphere is not 1")
    steps = [l for l in out.splitlines() if l.startswith("step")]
    check(len(steps) == len(rows), f"{len(steps)} progress lines for {len(rows)} steps")
    check("left ~" in steps[0], "progress lines lack the time-left estimate")
    print(f"ok: {len(snaps)} snapshots at {times}, {len(rows)} statistics rows")


def case_output_times_cleared(cwd):
    """`--set output.times=null` (or `[]`) takes back a list the config file gives, so a shipped
    config can be switched to a regular series from the command line."""
    code, _, err = run(["ic", "uniform", "--set", "n=4", "-o", "ic.hdf5"], cwd)
    check(code == 0, f"ic: {err}")
    cfg = write(Path(cwd, "run.yaml"), """ics: {file: ic.hdf5}
time: {end: 0.1}
gravity: {enabled: false}
hydro: {enabled: false}
output: {directory: out, times: [0.05]}
""")

    def times_of(directory):
        snaps = sorted(Path(cwd, directory).glob("snapshot_*.hdf5"))
        check([s.name for s in snaps] == [f"snapshot_{i:04d}.hdf5" for i in range(len(snaps))],
              f"{directory}: snapshots {[s.name for s in snaps]}")
        return [float(h5py.File(s, "r")["Header"].attrs["Time"]) for s in snaps]

    for cleared, directory, expected in (
            ("output.times=null", "interval", [0.0, 0.025, 0.05, 0.075, 0.1]),
            ("output.times=[]", "interval_list", [0.0, 0.025, 0.05, 0.075, 0.1])):
        code, _, err = run(["run", cfg, "--threads", "1", "--set", cleared, "--set",
                            "output.interval=0.025", "--set", f"output.directory={directory}"],
                           cwd, timeout=60)
        check(code == 0, f"--set {cleared} --set output.interval=0.025: {err}")
        times = times_of(directory)
        check(np.allclose(times, expected, rtol=0, atol=1e-15), f"--set {cleared}: times {times}")
        used = yaml.safe_load(Path(cwd, directory, "used_config.yaml").read_text())
        check(used["output"]["times"] is None, f"used_config.yaml output.times: {used['output']}")
    # Without an interval, no list means just the start and the end.
    code, _, err = run(["run", cfg, "--threads", "1", "--set", "output.times=[]", "--set",
                        "output.directory=ends"], cwd, timeout=60)
    check(code == 0, f"--set output.times=[]: {err}")
    check(times_of("ends") == [0.0, 0.1], f"--set output.times=[]: times {times_of('ends')}")
    print("ok: output.times=null and =[] take back the file's list")


def case_ids_beyond_birth_range(cwd):
    """IDs from 2^40 (the first that children of a run with births take, stardag/birth_ids.hpp)
    up to 2^64 - 1 are refused only when a module that spawns is on: with none (there is none
    yet) they run, in HDF5 and in Gadget binary with 64-bit IDs, and come out unchanged."""
    ic = make_ic(cwd, "uniform", "ic.hdf5", "n=4")
    with h5py.File(ic, "r+") as f:
        count = f["PartType0/ParticleIDs"].shape[0]
        ids = np.arange(2**40, 2**40 + count, dtype=np.uint64)
        ids[-1] = np.uint64(2**64 - 1)
        del f["PartType0/ParticleIDs"]
        f["PartType0/ParticleIDs"] = ids
    gadget_from_hdf5(ic, Path(cwd, "ic.gadget"), "--ids", "64")
    for name in ("ic.hdf5", "ic.gadget"):
        cfg = write(Path(cwd) / "run.yaml", f"""ics: {{file: {name}}}
time: {{end: 0.1}}
gravity: {{enabled: false}}
hydro: {{enabled: false}}
output: {{directory: out_{name.replace('.', '_')}}}
""")
        code, _, err = run(["run", cfg, "--threads", "1"], cwd, timeout=60)
        check(code == 0, f"{name}: IDs beyond 2^40 refused without births: {err}")
        with h5py.File(Path(cwd) / f"out_{name.replace('.', '_')}" / "snapshot_0001.hdf5") as f:
            out = f["PartType0/ParticleIDs"][...].astype(np.uint64)
        check(np.array_equal(np.sort(out), np.sort(ids)), f"{name}: IDs changed: {out[:4]}...")
    print("ok: IDs 2^40 ... 2^64 - 1 run without births and come out unchanged")


if __name__ == "__main__":
    name = sys.argv[1]
    cwd = workdir(name)
    globals()["case_" + name](cwd)
    cleanup(cwd)
