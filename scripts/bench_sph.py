#!/usr/bin/python3
"""SPH performance benchmark: the Sedov-Taylor blast on n^3 lattices or glasses (configs/sedov.yaml).

For each size it runs `stardag run` once and reports wall time per step, particle updates
per second per core, neighbour pairs per second per core, the core time in the density,
ghost, force and limiter tasks (the run's own accounting), and peak memory per particle;
every `--trace-every`-th step is traced (output/.../tasks/). With --check it also compares the
final snapshot with the exact solution (scripts/hydro/sedov.py).

    /usr/bin/python3 scripts/bench_sph.py                       # 64^3 and 128^3 to t = 0.05
    /usr/bin/python3 scripts/bench_sph.py --sizes 64 --threads 1 --end 0.01
    /usr/bin/python3 scripts/bench_sph.py --sizes 64 --glass --check  # a glass start
    /usr/bin/python3 scripts/bench_sph.py --sizes 64 --swift --check  # SWIFT's own set-up
--swift is SWIFT's SedovBlast_3D example as its makeIC.py and sedov.yml set it up: a glass,
E in the 15 particles nearest the centre, CFL 0.1 (the same criterion as hydro.courant 0.1).
The largest step is --max-step (default 0.01, so that the cold background sleeps until the
limiter wakes it ahead of the shock, as in SWIFT's set-up); results go to --out.
"""
import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_one(args, n):
    out = Path(args.out) / f"sedov_{n}"
    cmd = ["/usr/bin/time", "-v", str(args.stardag), "run", str(ROOT / "configs" / "sedov.yaml"),
           "--overwrite",
           "--threads", str(args.threads),
           "--set", f"ics.n={n}", "--set", f"time.end={args.end}",
           "--set", f"time.max_step={args.max_step}",
           "--set", f"output.times=[{args.end}]", "--set", f"output.directory={out}",
           "--set", f"output.task_trace={args.trace_every}"]
    if args.glass or args.swift:
        cmd += ["--set", "ics.arrangement=glass"]
    if args.swift:
        cmd += ["--set", "ics.injection_particles=15"]
    courant = 0.1 if args.swift and args.courant is None else args.courant
    if courant is not None:
        cmd += ["--set", f"hydro.courant={courant}"]
    for extra in args.set:
        cmd += ["--set", extra]
    if args.ranks > 1:
        cmd = ["mpirun", "--oversubscribe", "--allow-run-as-root", "-np", str(args.ranks)] + cmd
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"bench_sph: run failed for n = {n}:\n{proc.stderr[-2000:]}")
    text = proc.stdout
    run = re.search(r"run: (\d+) steps, ([\d.e+-]+) s wall, ([\d.e+-]+) particle updates", text)
    sph = re.search(r"sph: (\d+) density loops, ([\d.e+-]+) density and ([\d.e+-]+) force", text)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    steps, wall, updates = int(run.group(1)), float(run.group(2)), float(run.group(3))
    pairs = float(sph.group(2)) + float(sph.group(3))
    cores = args.threads * args.ranks
    tasks = re.search(r"hydro tasks \(core seconds\): density ([\d.e+-]+), ghost ([\d.e+-]+), "
                      r"force ([\d.e+-]+), limiter ([\d.e+-]+)", text)
    task_seconds = dict(zip(("density", "ghost", "force", "limiter"),
                            (float(tasks.group(k)) for k in range(1, 5))))
    result = {
        "n": n, "particles": n ** 3,
        "arrangement": "glass" if args.glass or args.swift else "lattice",
        "injection_particles": 15 if args.swift else 33, "courant": courant or 0.15,
        "threads": args.threads, "ranks": args.ranks,
        "end": args.end, "steps": steps, "wall_s": wall,
        "wall_per_step_ms": 1e3 * wall / steps,
        "updates": updates, "updates_per_s_per_core": updates / wall / cores,
        "us_per_update_core": 1e6 * wall * cores / updates,
        "neighbour_pairs_per_s_per_core": pairs / wall / cores,
        "task_core_s": task_seconds,
        "density_us_per_loop": 1e6 * task_seconds["density"] / float(sph.group(1)),
        "peak_rss_mb": int(rss.group(1)) / 1024 if rss else None,
        "bytes_per_particle": int(rss.group(1)) * 1024 / n ** 3 if rss else None,
    }
    if args.check:
        snapshots = sorted(out.glob("snapshot_*.hdf5"))
        check = subprocess.run(["/usr/bin/python3", str(ROOT / "scripts" / "hydro" / "sedov.py"),
                                str(out), "--png", str(out / "sedov.png")],
                               capture_output=True, text=True)
        if check.returncode == 0 and snapshots:
            result["accuracy"] = json.loads(check.stdout)
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--ranks", type=int, default=1)
    parser.add_argument("--end", type=float, default=0.05)
    parser.add_argument("--max-step", type=float, default=0.01)
    parser.add_argument("--trace-every", type=int, default=10)
    parser.add_argument("--check", action="store_true", help="compare with the exact solution")
    parser.add_argument("--glass", action="store_true",
                        help="start from a glass (ics.arrangement=glass, SWIFT's set-up)")
    parser.add_argument("--swift", action="store_true",
                        help="SWIFT's example: glass, E in 15 particles, Courant 0.1")
    parser.add_argument("--courant", type=float, help="hydro.courant (configs/sedov.yaml: 0.15)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="passed on to stardag run (repeatable)")
    parser.add_argument("--stardag", default=str(ROOT / "build" / "bin" / "stardag"))
    parser.add_argument("--out", default="output/bench_sph")
    args = parser.parse_args(argv)
    results = [run_one(args, n) for n in args.sizes]
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
