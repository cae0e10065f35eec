#!/usr/bin/python3
"""Checks that two stardag binaries give bitwise the same results on a fixed set of small
runs (1 and 2 threads, 2 and 3 MPI ranks, METIS and work-balanced domains): the proof that a
refactoring changed no result.

    /usr/bin/python3 scripts/compare_builds.py REFERENCE CANDIDATE [--cases NAME...]
        [--keep DIR] [--jobs N] [--candidate-set KEY=VALUE ...] [--details] [--timeout S]
    /usr/bin/python3 scripts/compare_builds.py --list    # the cases and their runs

Each case runs both binaries with the same arguments and compares: the exit codes (both 0);
the files written; every snapshot group, dataset (dtype, shape, bits; particles matched by
ParticleIDs) and attribute; statistics.csv but for its wall-time column; used_config.yaml
but for its comments (the first names the build); the task graphs of the traced steps
modulo node numbering, the tasks that ran on every rank (trace.json) and the task counts
of tasks/summary.csv. Prints `PASS name` or `FAIL name: <first difference>` per case and
exits with 1 if any case failed. --candidate-set adds an override to the candidate's runs
only, to see that a change is caught.
"""
import argparse
import csv
import fnmatch
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np

CONFIGS = Path(__file__).resolve().parent.parent / "configs"

# Small cells and frequent rebuilds so that runs of a few thousand particles still have
# hundreds of tasks and several rebuilds; a larger time.max_step than the default
# (end / 100) lets the particles spread over several time bins (individual steps).
COMMON = ["tasks.cell_max_particles=64", "tasks.rebuild_interval=8", "output.task_trace=7"]
PROBLEMS = {
    "sedov": ["ics.n=16", "time.end=0.04", "time.max_step=0.01",
              "output.times=[0.01,0.02,0.03]"],
    "sod": ["ics.n=32", "ics.transverse_layers=6", "time.end=0.08", "time.max_step=0.04",
            "output.times=[0.02,0.04,0.06]"],
    "evrard": ["ics.n=16", "time.end=0.3", "time.max_step=0.1", "output.interval=0.1"],
    "plummer": ["ics.particles=2000", "time.end=0.5", "time.max_step=0.25",
                "output.interval=0.125"],
    "gresho": ["ics.n=16", "ics.layers=6", "time.end=0.1", "time.max_step=0.05",
               "output.interval=0.025"],
}
# With domain.balance: seconds (the default) the domains are cut from measured task times,
# so two runs of one binary on several ranks may cut them differently and then differ
# (docs/engine.md). A threshold no imbalance reaches keeps the first cut, made from
# particle counts, for the whole run; the work-balanced cases below do re-cut, repeatably.
PINNED = ["domain.imbalance_threshold=1e9"]


def make_cases():
    """name -> (config, ranks, threads, overrides)."""
    cases = {}
    for problem, sets in PROBLEMS.items():
        for threads in (1, 2):
            cases[f"{problem}-1x{threads}"] = (problem, 1, threads, sets)
    for problem in ("sedov", "evrard", "plummer"):
        for ranks in (2, 3):
            cases[f"{problem}-{ranks}x1"] = (problem, ranks, 1, PROBLEMS[problem] + PINNED)
    cases["sedov-3x1-metis"] = ("sedov", 3, 1,
                                PROBLEMS["sedov"] + PINNED + ["domain.method=metis"])
    # A low threshold makes the work-balanced runs cut new domains at several rebuilds.
    cases["evrard-3x1-work"] = ("evrard", 3, 1, PROBLEMS["evrard"] +
                                ["domain.balance=work", "domain.imbalance_threshold=1.02"])
    cases["plummer-2x1-metis-work"] = ("plummer", 2, 1, PROBLEMS["plummer"] +
                                       ["domain.method=metis", "domain.balance=work",
                                        "domain.imbalance_threshold=1.02"])
    return cases


def command(binary, case, extra_sets):
    config, ranks, threads, sets = case
    # The same relative output.directory for both binaries (each runs in its own working
    # directory), so that /Parameters, which records it, can be compared exactly.
    args = [binary, "run", str(CONFIGS / f"{config}.yaml"), "--threads", str(threads)]
    for item in COMMON + sets + ["output.directory=out"] + extra_sets:
        args += ["--set", item]
    if ranks > 1:
        args = ["mpirun", "--oversubscribe", "-np", str(ranks)] + args
    return args


def run(binary, case, extra_sets, cwd, timeout):
    """Runs one binary in cwd; returns (exit code, stderr tail)."""
    cwd.mkdir(parents=True)
    session = cwd / "tmp"  # Open MPI's session files: private, so parallel jobs never clash
    session.mkdir()
    env = dict(os.environ, TMPDIR=str(session), OMPI_ALLOW_RUN_AS_ROOT="1",
               OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    with open(cwd / "stdout.txt", "w") as out, open(cwd / "stderr.txt", "w") as err:
        proc = subprocess.Popen(command(binary, case, extra_sets), cwd=cwd, env=env,
                                stdout=out, stderr=err)
        try:
            code = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            # SIGTERM first: mpirun then ends its ranks, which a SIGKILL of mpirun alone
            # could leave running; SIGKILL after a grace period.
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            code = f"timeout after {timeout:g} s"
    shutil.rmtree(session, ignore_errors=True)
    return code, (cwd / "stderr.txt").read_text()[-500:].strip()


class Mismatch(Exception):
    pass


def differ(message):
    raise Mismatch(message)


def fmt(value):
    """A value as text that shows every bit of a float."""
    if isinstance(value, (float, np.floating)):
        return f"{float(value)!r} ({float(value).hex()})"
    return repr(value.item() if isinstance(value, np.generic) else value)


# --- snapshots -------------------------------------------------------------------------

def bits(array):
    """Each element's bytes as one row: equal rows are bitwise equal elements (NaN, -0)."""
    array = np.ascontiguousarray(array)
    return array.reshape(-1).view(np.uint8).reshape(array.size, array.dtype.itemsize)


def first_bit_difference(a, b):
    """Flat index of the first element whose bits differ, the number that differ; or None."""
    if a.dtype.hasobject:  # variable-length strings have no fixed bytes to compare
        unequal = np.array([x != y for x, y in zip(a.reshape(-1), b.reshape(-1))], bool)
    else:
        unequal = np.any(bits(a) != bits(b), axis=1)
    where = np.flatnonzero(unequal)
    return (int(where[0]), len(where)) if len(where) else None


def compare_attributes(name, a, b, where):
    if sorted(a.attrs) != sorted(b.attrs):
        only_ref = sorted(set(a.attrs) - set(b.attrs))
        only_cand = sorted(set(b.attrs) - set(a.attrs))
        differ(f"{where} {name}: attributes only in reference {only_ref}, "
               f"only in candidate {only_cand}")
    for key in sorted(a.attrs):
        x, y = np.asarray(a.attrs[key]), np.asarray(b.attrs[key])
        if x.dtype != y.dtype or x.shape != y.shape or first_bit_difference(x, y):
            differ(f"{where} {name} attribute {key!r}: {fmt(a.attrs[key])} "
                   f"({x.dtype}) vs {fmt(b.attrs[key])} ({y.dtype})")


def id_order(group):
    """Sorting permutation by ParticleIDs (ranks write their own particles in turn), or None
    if the group has no unique IDs to match by."""
    if "ParticleIDs" not in group:
        return None
    ids = group["ParticleIDs"][...]
    order = np.argsort(ids, kind="stable")
    return order if len(np.unique(ids)) == len(ids) else None


def compare_snapshot(ref_path, cand_path, attributes):
    """The datasets, or (attributes=True) the attributes of every group and dataset."""
    where = ref_path.name
    with h5py.File(ref_path, "r") as a, h5py.File(cand_path, "r") as b:
        objects = {}
        for handle, label in ((a, "reference"), (b, "candidate")):
            names = {"/": "group"}
            handle.visititems(lambda n, o: names.__setitem__(
                "/" + n, "dataset" if isinstance(o, h5py.Dataset) else "group"))
            objects[label] = names
        if objects["reference"] != objects["candidate"]:
            ref, cand = objects["reference"], objects["candidate"]
            odd = sorted(k for k in set(ref) | set(cand) if ref.get(k) != cand.get(k))[0]
            differ(f"{where}: {odd} is {ref.get(odd, 'missing')} in reference, "
                   f"{cand.get(odd, 'missing')} in candidate")
        for name, kind in sorted(objects["reference"].items()):
            if attributes:
                compare_attributes(name, a[name], b[name], where)
            if attributes or kind == "group":
                continue
            x, y = a[name], b[name]
            if x.dtype != y.dtype or x.shape != y.shape:
                differ(f"{where} {name}: {x.dtype} {x.shape} vs {y.dtype} {y.shape}")
            x, y = x[...], y[...]
            # Rows are particles where the group has IDs: compare them in ID order.
            order_x, order_y = id_order(a[name].parent), id_order(b[name].parent)
            by_id = order_x is not None and order_y is not None and x.ndim >= 1 and \
                len(x) == len(order_x)
            if by_id:
                x, y = x[order_x], y[order_y]
            found = first_bit_difference(x, y)
            if found is None:
                continue
            flat, count = found
            index = np.unravel_index(flat, x.shape) if x.ndim else ()
            at = f"index {tuple(int(i) for i in index)}"
            if by_id:
                ids_x = a[name].parent["ParticleIDs"][...][order_x]
                ids_y = b[name].parent["ParticleIDs"][...][order_y]
                if not np.array_equal(ids_x, ids_y):
                    differ(f"{where} {a[name].parent.name}: other particles: ParticleIDs "
                           f"{ids_x[index[0]]} vs {ids_y[index[0]]} at sorted index {index[0]}")
                at = f"ParticleID {ids_x[index[0]]}" + \
                    (f" component {', '.join(str(int(i)) for i in index[1:])}"
                     if x.ndim > 1 else "")
            extra = ""
            if np.issubdtype(x.dtype, np.number):
                with np.errstate(all="ignore"):
                    largest = np.nanmax(np.abs(x.astype(float) - y.astype(float)))
                extra = f"; largest |difference| {largest:.3g}"
            differ(f"{where} {name} {at}: {fmt(x.reshape(-1)[flat])} vs "
                   f"{fmt(y.reshape(-1)[flat])} ({count} of {x.size} elements differ{extra})")


# --- text outputs ----------------------------------------------------------------------

def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def compare_csv(ref_path, cand_path, label, compared, key="step"):
    """Rows and the columns for which compared(column) holds, as text."""
    header, ref_rows = read_csv(ref_path)
    cand_header, cand_rows = read_csv(cand_path)
    if header != cand_header:
        differ(f"{label}: header {header} vs {cand_header}")
    if len(ref_rows) != len(cand_rows):
        differ(f"{label}: {len(ref_rows)} rows vs {len(cand_rows)}")
    columns = [i for i, c in enumerate(header) if compared(c)]
    for number, (x, y) in enumerate(zip(ref_rows, cand_rows), start=1):
        for i in columns:
            if x[i] != y[i]:
                differ(f"{label} row {number} ({key} {x[header.index(key)]}) column "
                       f"{header[i]}: {x[i]} vs {y[i]}")


def is_timing(column):
    # statistics.csv's timing is wall_seconds; other *_seconds/wall* columns are timings too.
    return column.startswith("wall") or column.endswith("_seconds")


def compare_used_config(ref_path, cand_path):
    # Comments carry no values; the first names the build (version and git commit).
    def values(path):
        return [l for l in path.read_text().splitlines() if not l.lstrip().startswith("#")]
    x, y = values(ref_path), values(cand_path)
    for number, (p, q) in enumerate(zip(x, y), start=1):
        if p != q:
            differ(f"used_config.yaml value line {number}: {p!r} vs {q!r}")
    if len(x) != len(y):
        differ(f"used_config.yaml: {len(x)} value lines vs {len(y)}")


# --- task traces -----------------------------------------------------------------------

def first_counter_difference(label, x, y):
    odd = sorted(set(x) | set(y), key=repr)
    odd = next(k for k in odd if x[k] != y[k])
    differ(f"{label}: {odd} occurs {x[odd]} times in reference, {y[odd]} in candidate")


def graph_summary(path):
    graph = json.loads(path.read_text())
    head = {k: v for k, v in graph.items()
            if k not in ("nodes", "edges") and not is_timing(k)}
    # A node is identified by what it does, not by its number in this build's graph.
    label = {n["id"]: (n["kind"], n["cell"], n["other_cell"], n["name"])
             for n in graph["nodes"]}
    nodes = Counter(label.values())
    runs = {}  # how often each node ran in the step (did work: an active cell)
    for n in graph["nodes"]:
        runs.setdefault(label[n["id"]], []).append(n["runs"])
    edges = Counter((label[s], label[t]) for s, t in graph["edges"])
    return head, nodes, runs, edges


def compare_graph(ref_path, cand_path):
    where = f"tasks/{ref_path.name}"
    (h1, n1, r1, e1), (h2, n2, r2, e2) = graph_summary(ref_path), graph_summary(cand_path)
    for key in sorted(set(h1) | set(h2)):
        if h1.get(key) != h2.get(key):
            differ(f"{where} {key}: {h1.get(key)} vs {h2.get(key)}")
    if n1 != n2:
        first_counter_difference(f"{where} node (kind, cell, other_cell, name)", n1, n2)
    if e1 != e2:
        first_counter_difference(f"{where} edge", e1, e2)
    for node in sorted(r1, key=repr):  # the same nodes; did the same tasks do work?
        if sorted(r1[node]) != sorted(r2[node]):
            differ(f"{where} node {node}: runs {sorted(r1[node])} vs {sorted(r2[node])}")


def trace_summary(path):
    trace = json.loads(path.read_text())
    other = {k: v for k, v in trace.get("otherData", {}).items() if not is_timing(k)}
    # The graph file is one rank's; the trace holds the tasks that ran on every rank.
    # Threads, times and node numbers are left out.
    tasks = Counter((e["pid"], e["cat"], e["name"], e["args"].get("cell"),
                     e["args"].get("particles"))
                    for e in trace["traceEvents"] if e.get("ph") == "X")
    return other, tasks


def compare_trace(ref_path, cand_path):
    where = f"tasks/{ref_path.name}"
    (o1, t1), (o2, t2) = trace_summary(ref_path), trace_summary(cand_path)
    for key in sorted(set(o1) | set(o2)):
        if o1.get(key) != o2.get(key):
            differ(f"{where} otherData {key}: {o1.get(key)} vs {o2.get(key)}")
    if t1 != t2:
        first_counter_difference(f"{where} task (rank, kind, name, cell, particles)", t1, t2)


# --- one case --------------------------------------------------------------------------

def output_files(directory):
    return sorted(str(p.relative_to(directory)) for p in directory.rglob("*")
                  if p.is_file() and p.name != ".stardag.lock")


def compare_outputs(ref, cand):
    """The first difference of each kind of output that differs, in order: [(kind, text)]."""
    files = output_files(ref)
    cand_files = output_files(cand)
    if files != cand_files:
        only_ref = sorted(set(files) - set(cand_files))
        only_cand = sorted(set(cand_files) - set(files))
        return [("files", f"files only in reference {only_ref[:5]}, "
                          f"only in candidate {only_cand[:5]}")]
    # Guards against a case that silently stopped testing something.
    for wanted in ("snapshot_0001.hdf5", "statistics.csv", "tasks/summary.csv"):
        if wanted not in files:
            return [("files", f"no {wanted} in {ref}")]
    snapshots = [f for f in files if f.endswith(".hdf5")]
    graphs = [f for f in files if f.endswith(".graph.json")]
    traces = [f for f in files if f.endswith(".trace.json")]
    # The .dot files are not compared: they label the nodes with measured times, and the
    # graph.json files hold the same graph.
    checks = [
        ("snapshot datasets",
         lambda: [compare_snapshot(ref / f, cand / f, attributes=False) for f in snapshots]),
        ("statistics.csv", lambda: compare_csv(ref / "statistics.csv", cand / "statistics.csv",
                                               "statistics.csv", lambda c: not is_timing(c))),
        ("task graphs", lambda: [compare_graph(ref / f, cand / f) for f in graphs]),
        ("task traces", lambda: [compare_trace(ref / f, cand / f) for f in traces]),
        ("task counts", lambda: compare_csv(
            ref / "tasks/summary.csv", cand / "tasks/summary.csv", "tasks/summary.csv",
            lambda c: c in ("step", "threads", "rank", "tasks") or c.startswith("tasks_"))),
        # Metadata last: a changed key (--candidate-set) is then reported by the data it
        # changed rather than by the /Parameters attribute that records it.
        ("snapshot attributes",
         lambda: [compare_snapshot(ref / f, cand / f, attributes=True) for f in snapshots]),
        ("used_config.yaml",
         lambda: compare_used_config(ref / "used_config.yaml", cand / "used_config.yaml")),
    ]
    found = []
    for kind, check in checks:
        try:
            check()
        except Mismatch as e:
            found.append((kind, str(e)))
    return found


def check_case(name, case, binaries, base, extra_sets, timeout):
    """Returns (name, [] if the builds agree else [(kind of output, first difference)])."""
    dirs = {}
    for label, binary in binaries.items():
        dirs[label] = base / name / label
        sets = extra_sets if label == "candidate" else []
        code, err = run(binary, case, sets, dirs[label], timeout)
        if code != 0:
            return name, [("exit code", f"{label} exited with {code}: {err}")]
    try:
        return name, compare_outputs(dirs["reference"] / "out", dirs["candidate"] / "out")
    except Exception as e:  # an unreadable file is a failed case, not a stopped check
        return name, [("outputs", f"cannot compare: {type(e).__name__}: {e}")]


def main():
    cases = make_cases()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("reference", nargs="?", help="stardag binary of before the change")
    parser.add_argument("candidate", nargs="?", help="stardag binary to check")
    parser.add_argument("--cases", nargs="+", metavar="NAME",
                        help="cases to run (shell patterns: 'sedov-*'); default all")
    parser.add_argument("--keep", metavar="DIR", help="keep the outputs in DIR (new or empty)")
    parser.add_argument("--jobs", type=int, default=1, help="cases run at once (default 1)")
    parser.add_argument("--candidate-set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra --set for the candidate's runs only (to test this check)")
    parser.add_argument("--details", action="store_true",
                        help="under a FAIL, the first difference of every kind of output")
    parser.add_argument("--timeout", type=float, default=300, help="seconds per run")
    parser.add_argument("--list", action="store_true", help="print the cases and their runs")
    args = parser.parse_args()

    chosen = list(cases)
    if args.cases:
        chosen = [n for n in cases if any(fnmatch.fnmatchcase(n, p) for p in args.cases)]
        unmatched = [p for p in args.cases if not fnmatch.filter(cases, p)]
        if unmatched:
            parser.error(f"no case matches {unmatched}; cases: {' '.join(cases)}")
    if args.list:
        for name in chosen:
            print(name + ": " + " ".join(command("stardag", cases[name], [])))
        return 0
    if not args.reference or not args.candidate:
        parser.error("REFERENCE and CANDIDATE binaries are required")

    for label, path in (("reference", args.reference), ("candidate", args.candidate)):
        if not Path(path).is_file() or not os.access(path, os.X_OK):
            parser.error(f"{label} {path}: not an executable file")
    if args.keep:
        base = Path(args.keep).resolve()
        base.mkdir(parents=True, exist_ok=True)
        if any(base.iterdir()):
            parser.error(f"--keep {base}: not empty")
    else:
        base = Path(tempfile.mkdtemp(prefix="compare_builds."))
    # Copies, so that a rebuild of either binary during the check cannot mix two builds.
    (base / "bin").mkdir()
    binaries = {label: str(shutil.copy2(path, base / "bin" / label))
                for label, path in (("reference", args.reference),
                                    ("candidate", args.candidate))}

    start = time.monotonic()
    failed = 0
    try:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            results = pool.map(lambda n: check_case(n, cases[n], binaries, base,
                                                    args.candidate_set, args.timeout), chosen)
            for name, found in results:
                if not found:
                    print(f"PASS {name}", flush=True)
                    continue
                failed += 1
                others = [kind for kind, _ in found[1:]]
                print(f"FAIL {name}: {found[0][1]}" +
                      (f" (also differ: {', '.join(others)})" if others else ""), flush=True)
                if args.details:
                    for kind, text in found[1:]:
                        print(f"    {kind}: {text}", flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)
    print(f"{len(chosen) - failed} of {len(chosen)} cases passed in "
          f"{time.monotonic() - start:.0f} s" + (f"; outputs in {base}" if args.keep else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
