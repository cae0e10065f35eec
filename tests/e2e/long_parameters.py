"""A run with 10,000 output times: the resolved output.times is too long for an HDF5
attribute (64 KiB in the object header), so /Parameters records it as a string dataset of
that name, while shorter values, long lists among them, stay attributes. The snapshots are
byte-identical with 1 and 2 threads, yt loads them, and a run started from one reads its
recorded ics.symmetry_breaking (and so is not displaced again).

The run writes a snapshot per distinct time after the start (times outside the run are
refused), so the 10,000 entries hold four distinct times, the last the end: five snapshots
and a few seconds, where 10,000 distinct times would write 10,000 snapshots of 80 KB of
parameters each."""
import filecmp
from pathlib import Path

import h5py
import numpy as np

from harness import check, cleanup, run, workdir, write

END = 0.001
DISTINCT = [0.00025, 0.0005, 0.00075, END]
LONG = [DISTINCT[i * len(DISTINCT) // 10000] for i in range(10000)]
FINE = [DISTINCT[i * len(DISTINCT) // 5000] for i in range(5000)]  # about 40 KB of text


def config(cwd, times):
    listed = ", ".join(repr(t) for t in times)
    return write(Path(cwd, "run.yaml"), f"""units: {{length_cm: 1, mass_g: 1, velocity_cm_s: 1,
  gravitational_constant: 1}}
ics: {{generator: sedov, n: 8, density: 1, energy: 1, injection_particles: 33,
  pressure: 1.0e-6}}
time: {{end: {END}}}
gravity: {{enabled: false}}
output:
  directory: out
  times: [{listed}]
""")


def run_with(cwd, times, threads):
    cwd.mkdir()
    code, _, err = run(["run", config(cwd, times), "--threads", threads], cwd)
    check(code == 0, f"run with {len(times)} output times on {threads} threads: exit {code}: {err}")
    snapshots = sorted(Path(cwd, "out").glob("snapshot_*.hdf5"))
    check([p.name for p in snapshots] == [f"snapshot_{k:04d}.hdf5" for k in range(5)],
          f"{len(times)} output times: snapshots {[p.name for p in snapshots]}")
    return snapshots


def recorded(snapshot, key):
    """The /Parameters value of key as text, and whether it is an attribute or a dataset."""
    with h5py.File(snapshot, "r") as f:
        group = f["Parameters"]
        if key in group.attrs:
            value, form = group.attrs[key], "attribute"
        else:
            check(key in group, f"{snapshot.name}: /Parameters does not record {key}")
            check(isinstance(group[key], h5py.Dataset) and group[key].shape == (),
                  f"{snapshot.name}: /Parameters/{key} is not a scalar dataset")
            value, form = group[key][()], "dataset"
    return (value.decode() if isinstance(value, bytes) else str(value)), form


def as_list(text):
    check(text.startswith("[") and text.endswith("]"), f"not a list: {text[:40]}...")
    return [float(v) for v in text[1:-1].split(",")]


def main():
    base = workdir("long_parameters")
    runs = [run_with(base / f"threads-{threads}", LONG, threads) for threads in (1, 2)]
    for one, two in zip(*runs):
        check(filecmp.cmp(one, two, shallow=False), f"{one.name} differs between 1 and 2 threads")
    for snapshot in runs[0]:
        text, form = recorded(snapshot, "output.times")
        check(form == "dataset", f"{snapshot.name}: output.times is an {form}")
        check(len(text) > 65536, f"{snapshot.name}: output.times only {len(text)} characters")
        check(as_list(text) == LONG, f"{snapshot.name}: recorded output.times differ from the list")
        n, form = recorded(snapshot, "ics.n")
        check((n, form) == ("8", "attribute"), f"{snapshot.name}: ics.n = {n} ({form})")
    print(f"ok: {len(LONG)} output times ({len(text)} characters) recorded as the dataset "
          f"/Parameters/output.times; {len(runs[0])} snapshots byte-identical with 1 and 2 threads")

    import yt

    yt.set_log_level(40)
    with h5py.File(runs[0][1], "r") as f:
        time = float(f["Header"].attrs["Time"])
    ds = yt.load(str(runs[0][1]))
    yt_time = float(ds.current_time.to("code_time").v)
    check(abs(yt_time - time) <= 1e-12 * time and abs(time - DISTINCT[0]) < 1e-12,
          f"yt: current_time {yt_time}, Header/Time {time}, expected {DISTINCT[0]}")
    print(f"ok: yt.load({runs[0][1].name}): current_time {yt_time:g} code_time")

    # A run from a snapshot with the dataset: ics.symmetry_breaking is still read, so the
    # gas starts where the snapshot left it.
    again = base / "again"
    again.mkdir()
    cfg = write(again / "run.yaml", f"""units: {{length_cm: 1, mass_g: 1, velocity_cm_s: 1,
  gravitational_constant: 1}}
ics: {{file: {runs[0][1]}}}
time: {{end: 0.0005}}
gravity: {{enabled: false}}
output: {{directory: out}}
""")
    code, _, err = run(["run", cfg, "--threads", 1], again)
    check(code == 0, f"run from {runs[0][1].name}: exit {code}: {err}")

    def gas(path):
        with h5py.File(path, "r") as f:
            order = np.argsort(f["PartType0/ParticleIDs"][...])
            return f["PartType0/Coordinates"][...][order]

    check(np.array_equal(gas(runs[0][1]), gas(again / "out" / "snapshot_0000.hdf5")),
          "the run from the snapshot moved its gas at the start (displaced again)")
    print("ok: a run from that snapshot reads its ics.symmetry_breaking (gas not displaced again)")

    # A long list that fits stays an attribute, as before.
    fine = run_with(base / "fine", FINE, 1)
    for snapshot in fine:
        text, form = recorded(snapshot, "output.times")
        check(form == "attribute", f"{snapshot.name}: a {len(text)}-character list is a {form}")
        check(as_list(text) == FINE, f"{snapshot.name}: recorded output.times differ from the list")
    print(f"ok: {len(FINE)} output times ({len(text)} characters) stay an attribute")
    cleanup(base)


if __name__ == "__main__":
    main()
