// Scheduling overhead of a step's graph: microseconds per task for empty tasks in graphs of
// 10^3..10^5 nodes, a bare oneTBB graph of empty continue_nodes beside the same graph whose
// is stardag's own TaskGraph (std::function bodies with the active-cell check, the failure
// check and the profiler's ScopedTask, with profiling off and on). Shapes: a chain (no parallelism:
// pure per-node cost) and a fan-out (one source -> N nodes -> one sink: spawning and joining), on 1
// and 2 threads.
//
//   build/bin/bench_scheduling --benchmark_repetitions=5 --benchmark_report_aggregates_only
// The us_per_task counter is the figure to compare.
#include <benchmark/benchmark.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>

#include <cstdint>
#include <deque>
#include <vector>

#include "stardag/tasks/profiler.hpp"
#include "stardag/tasks/task_graph.hpp"
#include "stardag/tasks/task_kinds.hpp"

namespace stardag::tasks {
namespace {

enum class Shape { chain, fan_out };

using Node = tbb::flow::continue_node<tbb::flow::continue_msg>;

void per_task_counter(benchmark::State& state, std::int32_t n) {
  // Inverted rate of n * 1e-6 per iteration: microseconds per task.
  state.counters["us_per_task"] = benchmark::Counter(
      static_cast<double>(n) * 1e-6,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void run_bare(benchmark::State& state, Shape shape) {
  const auto n = static_cast<std::int32_t>(state.range(0));
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(state.range(1)));
  // Built once and re-triggered, as stardag runs a graph every step until the next rebuild.
  tbb::flow::graph g;
  std::deque<Node> nodes;
  for (std::int32_t i = 0; i < n; ++i) nodes.emplace_back(g, [](const tbb::flow::continue_msg&) {});
  Node source(g, [](const tbb::flow::continue_msg&) {});
  Node sink(g, [](const tbb::flow::continue_msg&) {});
  if (shape == Shape::chain) {
    for (std::int32_t i = 1; i < n; ++i) tbb::flow::make_edge(nodes[i - 1], nodes[i]);
  } else {
    for (Node& node : nodes) {
      tbb::flow::make_edge(source, node);
      tbb::flow::make_edge(node, sink);
    }
  }
  Node& first = shape == Shape::chain ? nodes.front() : source;
  for (auto _ : state) {
    first.try_put(tbb::flow::continue_msg());
    g.wait_for_all();
  }
  per_task_counter(state, n);
}

// The same shapes as stardag's TaskGraph, whose bodies check their cell's active flag as
// the engine's do; the fan-out's source and sink are hubs.
void run_stardag(benchmark::State& state, Shape shape, bool profiled) {
  const auto n = static_cast<std::int32_t>(state.range(0));
  const auto threads = static_cast<int>(state.range(1));
  tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(threads));
  std::vector<char> active(static_cast<std::size_t>(n), 1);
  Profiler profiler;
  TaskGraph graph(profiler);
  const int source =
      shape == Shape::fan_out ? graph.add_hub(::stardag::test_kinds::kind("drifted")) : -1;
  const int sink =
      shape == Shape::fan_out ? graph.add_hub(::stardag::test_kinds::kind("drifted")) : -1;
  int previous = -1;
  for (std::int32_t i = 0; i < n; ++i) {
    const int id = graph.add(
        ::stardag::test_kinds::kind("drift"), i,
        [&active, i]() -> std::uint64_t { return active[static_cast<std::size_t>(i)] ? 1 : 0; });
    if (shape == Shape::chain) {
      if (previous >= 0) graph.depend(previous, id);
    } else {
      graph.depend(source, id);
      graph.depend(id, sink);
    }
    previous = id;
  }
  for (auto _ : state) {
    if (profiled) profiler.begin_step(0, threads, 0);
    graph.run();
    if (profiled) benchmark::DoNotOptimize(profiler.end_step());
  }
  per_task_counter(state, n);
}

void sizes_and_threads(benchmark::internal::Benchmark* b) {
  b->ArgNames({"nodes", "threads"});
  for (const int threads : {1, 2}) {
    for (const int n : {1000, 10000, 100000}) b->Args({n, threads});
  }
  b->UseRealTime()->Unit(benchmark::kMicrosecond);
}

void BM_BareChain(benchmark::State& s) { run_bare(s, Shape::chain); }
void BM_StardagChain(benchmark::State& s) { run_stardag(s, Shape::chain, false); }
void BM_StardagChainProfiled(benchmark::State& s) { run_stardag(s, Shape::chain, true); }
void BM_BareFanOut(benchmark::State& s) { run_bare(s, Shape::fan_out); }
void BM_StardagFanOut(benchmark::State& s) { run_stardag(s, Shape::fan_out, false); }
void BM_StardagFanOutProfiled(benchmark::State& s) { run_stardag(s, Shape::fan_out, true); }

BENCHMARK(BM_BareChain)->Apply(sizes_and_threads);
BENCHMARK(BM_StardagChain)->Apply(sizes_and_threads);
BENCHMARK(BM_StardagChainProfiled)->Apply(sizes_and_threads);
BENCHMARK(BM_BareFanOut)->Apply(sizes_and_threads);
BENCHMARK(BM_StardagFanOut)->Apply(sizes_and_threads);
BENCHMARK(BM_StardagFanOutProfiled)->Apply(sizes_and_threads);

}  // namespace
}  // namespace stardag::tasks

BENCHMARK_MAIN();
