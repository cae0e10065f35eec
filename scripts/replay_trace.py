#!/usr/bin/python3
"""Replays a recorded task graph with its measured task times on P simulated threads and
predicts the wall time and speed-up of the step for P = 1..64: the scaling experiment beyond
the cores of the machine that recorded it.

    scripts/replay_trace.py output/tasks/step_000001.graph.json [-o speedup.png]
    scripts/replay_trace.py output/tasks/step_000001.dot

The model is greedy list scheduling: a task becomes ready when its last predecessor finishes,
an idle thread always takes a ready task (by default the one with the longest path still ahead
of it, ties to the smaller node id), and a task keeps its measured duration plus
--overhead-us. P = 1 gives the work; enough threads give the span (critical path). A greedy
schedule on P threads can be slower than on fewer (Graham's anomalies, column greedy_wall_s);
the predicted wall_s is the best schedule on at most P threads, so it never grows with P.

More ranks (--ranks R1 R2 ...), from one rank's graph of a run on R ranks (graph.json): the
step on R' ranks is modelled as this rank's graph with every task R / R' as long (the same
work per cell, R / R' as many cells per rank; the halo's extra work is left out) on the
threads the run had, plus one message latency (--latency-us; 20 us is what a message
through the graph's message nodes takes between two ranks of this 2-core machine,
tests/unit/test_messages.cpp) per exchange phase of the graph. A lower bound: it assumes
the balance and the halo fraction of the measured run.

    scripts/replay_trace.py output/tasks/step_000050.graph.json --ranks 4 8 16
"""
import argparse
import heapq
import json
import re
import sys


def load_graph_json(path):
    with open(path) as f:
        g = json.load(f)
    nodes = sorted(g["nodes"], key=lambda n: n["id"])
    if [n["id"] for n in nodes] != list(range(len(nodes))):
        sys.exit(f"replay_trace: {path}: node ids are not 0..{len(nodes) - 1}")
    durations = [n["duration_us"] * 1e-6 for n in nodes]
    flights = [n.get("flight_us", 0.0) * 1e-6 if n["kind"].startswith("receive_") else None
               for n in nodes]
    starts = [n.get("start_us", 0.0) if n.get("runs", 1) else float("inf") for n in nodes]
    edges = [(a, b) for a, b in g["edges"]]
    info = {k: g[k] for k in ("step", "rank", "threads", "wall_seconds") if k in g}
    info["receive_flights"] = [f for f in flights if f is not None]
    info["receive_phases"] = len({n["kind"] for n in nodes if n["kind"].startswith("receive_")})
    return durations, edges, starts, info


NODE = re.compile(r'^\s*n(\d+)\s*\[(.*)\];\s*$')
EDGE = re.compile(r'^\s*n(\d+)\s*->\s*n(\d+)\s*;?\s*$')
DURATION = re.compile(r'duration_us="([0-9.eE+-]+)"')


def load_dot(path):
    """Reads the DOT files stardag writes (nodes n<id> with a duration_us attribute)."""
    durations, edges = {}, []
    with open(path) as f:
        for line in f:
            if m := EDGE.match(line):
                edges.append((int(m[1]), int(m[2])))
            elif m := NODE.match(line):
                d = DURATION.search(m[2])
                durations[int(m[1])] = float(d[1]) * 1e-6 if d else 0.0
    n = len(durations)
    if sorted(durations) != list(range(n)):
        sys.exit(f"replay_trace: {path}: node ids are not 0..{n - 1}")
    return [durations[i] for i in range(n)], edges, [0.0] * n, {}


def successors_of(n, edges):
    succ = [[] for _ in range(n)]
    indeg = [0] * n
    for a, b in edges:
        if not (0 <= a < n and 0 <= b < n):
            sys.exit(f"replay_trace: edge {a} -> {b} names a missing node")
        succ[a].append(b)
        indeg[b] += 1
    return succ, indeg


def topological(n, succ, indeg):
    indeg = indeg[:]
    order = [v for v in range(n) if indeg[v] == 0]
    for v in order:  # grows while it is walked
        for w in succ[v]:
            indeg[w] -= 1
            if indeg[w] == 0:
                order.append(w)
    if len(order) != n:
        sys.exit("replay_trace: the graph has a cycle")
    return order


def span_and_levels(durations, succ, order):
    """Critical path, and per node the longest path from its start to the end (bottom level)."""
    bottom = [0.0] * len(durations)
    for v in reversed(order):
        bottom[v] = durations[v] + max((bottom[w] for w in succ[v]), default=0.0)
    return max(bottom, default=0.0), bottom


def simulate(durations, succ, indeg, priority, threads):
    """Makespan of greedy list scheduling on `threads` threads, and whether a ready task ever
    had to wait for a thread (if none did, more threads cannot change the schedule)."""
    indeg = indeg[:]
    ready = [(priority[v], v) for v in range(len(durations)) if indeg[v] == 0]
    heapq.heapify(ready)
    running = []  # (finish time, node)
    now, free, waited = 0.0, threads, False
    while ready or running:
        while free and ready:
            _, v = heapq.heappop(ready)
            heapq.heappush(running, (now + durations[v], v))
            free -= 1
        if ready:
            waited = True
        now, v = heapq.heappop(running)
        finished = [v]
        while running and running[0][0] == now:  # every task ending now frees its thread first
            finished.append(heapq.heappop(running)[1])
        free += len(finished)
        for v in finished:
            for w in succ[v]:
                indeg[w] -= 1
                if indeg[w] == 0:
                    heapq.heappush(ready, (priority[w], w))
    return now, waited


def replay(durations, edges, starts, max_threads, order_by="critical", overhead=0.0,
           powers=False):
    n = len(durations)
    durations = [d + overhead for d in durations]
    succ, indeg = successors_of(n, edges)
    order = topological(n, succ, indeg)
    span, bottom = span_and_levels(durations, succ, order)
    if order_by == "critical":
        priority = [(-bottom[v], v) for v in range(n)]
    elif order_by == "measured":
        priority = [(starts[v], v) for v in range(n)]
    else:
        priority = [(v,) for v in range(n)]
    work = sum(durations)
    rows, saturated, best = [], None, float("inf")
    counts = range(1, max_threads + 1)
    if powers:
        counts = sorted({min(2**k, max_threads) for k in range(max_threads.bit_length() + 1)})
    for p in counts:
        if saturated is None:
            greedy, waited = simulate(durations, succ, indeg, priority, p)
            if not waited:
                saturated = greedy
        else:
            greedy = saturated
        # Greedy schedules can take longer on more threads (Graham's anomalies); P threads
        # can always run the schedule of fewer, so the prediction is the best so far.
        best = min(best, greedy)
        rows.append({"threads": p, "wall_seconds": best, "greedy_wall_seconds": greedy,
                     "speedup": work / best if best > 0 else 1.0,
                     "efficiency": work / (p * best) if best > 0 else 1.0})
    return {"tasks": n, "edges": len(edges), "work_seconds": work, "span_seconds": span,
            "speedup_bound": work / span if span > 0 else 1.0, "replay": rows}


def plot(result, info, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = [r["threads"] for r in result["replay"]]
    s = [r["speedup"] for r in result["replay"]]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(p, p, ":", color="grey", label="ideal")
    ax.axhline(result["speedup_bound"], color="tab:red", linestyle="--",
               label=f"work / span = {result['speedup_bound']:.3g}")
    ax.plot(p, s, "o-", markersize=3, label="replayed (list scheduling)")
    if info.get("wall_seconds") and info.get("threads"):
        ax.plot([info["threads"]], [result["work_seconds"] / info["wall_seconds"]], "k*",
                markersize=10, label="measured run")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log", base=2)
    ax.set_xlabel("threads P")
    ax.set_ylabel("speed-up (work / wall)")
    ax.set_title(f"step {info.get('step', '?')}: {result['tasks']} tasks")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("graph", help="step_NNNNNN.graph.json or step_NNNNNN.dot")
    parser.add_argument("-P", "--max-threads", type=int, default=64)
    parser.add_argument("--order", choices=["critical", "id", "measured"], default="critical",
                        help="which ready task an idle thread takes: longest path ahead "
                             "(default), smallest node id, or as in the measured run")
    parser.add_argument("--overhead-us", type=float, default=0.0,
                        help="scheduling cost added to every task, microseconds")
    parser.add_argument("--powers", action="store_true",
                        help="only P = 1, 2, 4, ... (quicker on graphs of 10^5 tasks)")
    parser.add_argument("--ranks", type=int, nargs="+",
                        help="also predict the step on these rank counts (graph.json of a run "
                             "on --measured-ranks ranks)")
    parser.add_argument("--latency-us", type=float, default=20.0,
                        help="one message's latency for --ranks, microseconds")
    parser.add_argument("--measured-ranks", type=int, default=1,
                        help="ranks of the run that recorded the graph (default 1)")
    parser.add_argument("-o", "--output", help="PNG of the speed-up against P")
    parser.add_argument("--json", help="write the results as JSON to this file")
    args = parser.parse_args()
    if args.max_threads < 1:
        sys.exit("replay_trace: --max-threads must be at least 1")

    if args.graph.endswith(".dot"):
        durations, edges, starts, info = load_dot(args.graph)
    else:
        durations, edges, starts, info = load_graph_json(args.graph)
    result = replay(durations, edges, starts, args.max_threads, args.order,
                    args.overhead_us * 1e-6, args.powers)
    result.update({"source": args.graph, "order": args.order, **info})

    print(f"# {args.graph}: {result['tasks']} tasks, {result['edges']} edges")
    print(f"# work {result['work_seconds']:.6g} s, span {result['span_seconds']:.6g} s, "
          f"speed-up bound {result['speedup_bound']:.4g}")
    if info.get("wall_seconds"):
        print(f"# measured: wall {info['wall_seconds']:.6g} s on {info.get('threads')} threads")
    print(f"{'threads':>7} {'wall_s':>12} {'speedup':>9} {'efficiency':>10} {'greedy_wall_s':>13}")
    for r in result["replay"]:
        print(f"{r['threads']:7d} {r['wall_seconds']:12.6g} {r['speedup']:9.4f} "
              f"{r['efficiency']:10.4f} {r['greedy_wall_seconds']:13.6g}")
    if args.ranks:
        threads = int(info.get("threads") or 1)
        latency = args.latency_us * 1e-6
        phases = info.get("receive_phases", 0)
        rows = []
        print(f"# more ranks ({threads} threads each, {phases} exchange phases, latency "
              f"{latency * 1e6:.1f} us):")
        print(f"{'ranks':>7} {'wall_s':>12} {'speedup':>9}")
        base = None
        for ranks in [args.measured_ranks] + args.ranks:
            scale = args.measured_ranks / ranks
            r = replay([d * scale for d in durations], edges, starts, threads, args.order,
                       args.overhead_us * 1e-6, False)
            wall = r["replay"][-1]["wall_seconds"] + (phases * latency if ranks > 1 else 0.0)
            base = base or wall
            rows.append({"ranks": ranks, "wall_seconds": wall, "speedup": base / wall})
            print(f"{ranks:7d} {wall:12.6g} {base / wall:9.4f}")
        result["ranks"] = rows
    result.pop("receive_flights", None)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    if args.output:
        plot(result, info, args.output)
        print(f"# plot -> {args.output}")


if __name__ == "__main__":
    main()
