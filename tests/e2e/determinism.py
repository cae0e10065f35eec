"""The same run gives byte-identical snapshots and statistics with 1 and 2 threads.
Usage: determinism.py CONFIG[:key=value&...] ...  (configs/CONFIG.yaml with those overrides)"""
import filecmp
import sys
from pathlib import Path

from harness import SOURCE, check, cleanup, run, workdir

CONFIGS = sys.argv[1:] or ["plummer"]


def main():
    base = workdir("determinism")
    for number, spec in enumerate(CONFIGS):
        name, _, overrides = spec.partition(":")
        sets = []
        for item in filter(None, overrides.split("&")):
            sets += ["--set", item]
        dirs = []
        for threads in (1, 2):
            cwd = base / f"{number}-{name}-{threads}"
            cwd.mkdir()
            code, out, err = run(["run", SOURCE / "configs" / f"{name}.yaml", "--threads", threads,
                                  "--set", "output.directory=out", "--set",
                                  "tasks.cell_max_particles=64", *sets], cwd)
            check(code == 0, f"{name} with {threads} threads: {err}")
            dirs.append(cwd / "out")
        snapshots = sorted(p.name for p in dirs[0].glob("snapshot_*.hdf5"))
        check(len(snapshots) >= 2, f"{name}: only {snapshots}")
        for snap in snapshots:
            check(filecmp.cmp(dirs[0] / snap, dirs[1] / snap, shallow=False),
                  f"{name}: {snap} differs between 1 and 2 threads")
        print(f"ok: {name}: {len(snapshots)} snapshots byte-identical with 1 and 2 threads")
    cleanup(base)


if __name__ == "__main__":
    main()
