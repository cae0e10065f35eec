"""A traced run writes, per traced step, a Chrome trace that Perfetto's JSON reader accepts,
a DOT graph that graphviz renders and a summary row whose span never exceeds its wall time
(trace_tools.py checks each), on one rank and on two; on two, the halo messages appear as
spans on rows of their own that overlap the tasks, and the summary says how much of their
flight the tasks hid."""
import csv
import json
import os
import subprocess
import sys
from pathlib import Path

from harness import PYTHON, SOURCE, STARDAG, check, cleanup, run, workdir

MPIEXEC = os.environ.get("MPIEXEC", "mpirun")
TOOLS = SOURCE / "tests" / "e2e" / "trace_tools.py"
SETS = ["--set", "ics.particles=3000", "--set", "time.end=1", "--set", "time.max_step=0.1",
        "--set", "output.task_trace=5",
        "--set", "tasks.cell_max_particles=100"]


def check_traces(directory, ranks):
    proc = subprocess.run([PYTHON, str(TOOLS), str(directory), "-P", "16"], capture_output=True,
                          text=True)
    check(proc.returncode == 0, f"trace_tools: {proc.stdout}{proc.stderr}")
    with open(directory / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    check(len(rows) >= 3, f"only {len(rows)} summary rows")
    check({int(r["rank"]) for r in rows} == set(range(ranks)), "summary lacks a rank")
    for r in rows:
        check(float(r["span"]) <= float(r["wall"]), f"span > wall in {r}")
        check(int(r["threads"]) >= 1, "threads column")
        hidden = float(r["hidden_fraction"])
        check(0.0 <= hidden <= 1.0, f"hidden_fraction {hidden} outside [0, 1]")
        if ranks == 1:
            check(float(r["message_seconds"]) == 0.0, "messages on one rank")
    if ranks > 1:
        check_messages(directory, rows)
    print(f"ok: {len(rows)} summary rows on {ranks} rank(s); {proc.stdout.strip().splitlines()[-1]}")


def check_messages(directory, rows):
    """Sends and receives of every exchange phase run on "messages" rows, overlapping tasks."""
    trace = json.loads(next(directory.glob("step_*.trace.json")).read_text())
    names = {(e["pid"], e["tid"]): e["args"]["name"] for e in trace["traceEvents"]
             if e["ph"] == "M" and e["name"] == "thread_name"}
    spans = [e for e in trace["traceEvents"] if e["ph"] == "X"]
    messages = [e for e in spans if e["cat"].startswith(("send_", "receive_"))]
    kinds = {e["cat"] for e in messages}
    check({"send_positions", "receive_positions"} <= kinds, f"message kinds traced: {kinds}")
    check(all(names[(e["pid"], e["tid"])].startswith("messages") for e in messages),
          "a message span is on a worker's row")
    tasks = [e for e in spans if e not in messages]
    overlapping = sum(1 for m in messages for t in tasks if t["pid"] == m["pid"] and
                      t["ts"] < m["ts"] + m["dur"] and m["ts"] < t["ts"] + t["dur"])
    check(overlapping > 0, "no task overlaps a message in flight")
    flight = sum(float(r["message_seconds"]) for r in rows)
    hidden = sum(float(r["message_seconds"]) * float(r["hidden_fraction"]) for r in rows)
    check(flight > 0, "no message time in the summary")
    print(f"ok: {len(messages)} message spans ({sorted(kinds)}); {hidden / flight:.0%} of "
          f"{flight * 1e3:.1f} ms of message flight hidden behind tasks")


def main():
    cwd = workdir("traces")
    config = SOURCE / "configs" / "plummer.yaml"
    code, _, err = run(["run", config, "--threads", "2", "--set", "output.directory=one", *SETS],
                       cwd)
    check(code == 0, f"traced run failed: {err}")
    check_traces(cwd / "one" / "tasks", 1)
    proc = subprocess.run([MPIEXEC, "--oversubscribe", "--allow-run-as-root", "-np", "2", STARDAG,
                           "run", str(config), "--threads", "1", "--set", "output.directory=two",
                           *SETS], cwd=cwd, capture_output=True, text=True, timeout=200)
    check(proc.returncode == 0, f"traced MPI run failed: {proc.stderr}")
    check_traces(cwd / "two" / "tasks", 2)
    cleanup(cwd)


if __name__ == "__main__":
    main()
