// The task profiler and its writers: recording from many threads, the critical path on
// graphs whose span is known by hand, the summary row, and the trace, DOT and graph files.
#include <gtest/gtest.h>
#include <tbb/flow_graph.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "stardag/io/atomic_file.hpp"
#include "stardag/tasks/graph_record.hpp"
#include "stardag/tasks/profiler.hpp"
#include "stardag/tasks/task_kinds.hpp"
#include "stardag/tasks/trace_writer.hpp"

namespace stardag::tasks {
namespace {

// Kinds of ordinary tasks (messages are traced apart), in turn.
TaskKind kind_of(std::size_t i) {
  std::vector<TaskKind> tasks;
  for (const TaskKindInfo& info : task_kinds())
    if (!is_message(info.kind)) tasks.push_back(info.kind);
  return tasks[i % tasks.size()];
}

std::vector<std::string> split(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::stringstream stream(line);
  std::string field;
  while (std::getline(stream, field, separator)) fields.push_back(field);
  return fields;
}

// A graph and a trace built by hand: node i ran for durations_us[i] on thread i % 2.
struct HandMade {
  GraphRecord graph;
  StepTrace trace;
};

HandMade hand_made(const std::vector<double>& durations_us,
                   const std::vector<std::pair<int, int>>& edges) {
  HandMade h;
  h.trace.step = 7;
  h.trace.threads = 2;
  h.trace.rank = 0;
  h.trace.start_ns = 1'000'000;
  std::int64_t t = h.trace.start_ns;
  for (std::size_t i = 0; i < durations_us.size(); ++i) {
    const std::int32_t node = h.graph.add_node(kind_of(i), static_cast<std::int32_t>(i));
    const auto ns = static_cast<std::int64_t>(durations_us[i] * 1000.0);
    h.trace.events.push_back({node, kind_of(i), static_cast<std::int32_t>(i),
                              static_cast<std::int32_t>(i % 2), 10 * i, t, t + ns});
    t += ns;
  }
  for (const auto& [a, b] : edges) h.graph.add_edge(a, b);
  h.trace.end_ns = t;
  h.trace.wall_seconds = 1e-9 * static_cast<double>(t - h.trace.start_ns);
  return h;
}

TEST(Profiler, KeepsEveryEventFromManyThreads) {
  Profiler profiler;
  constexpr int kTasks = 200000;
  profiler.begin_step(3, tbb::this_task_arena::max_concurrency(), 0);
  ASSERT_TRUE(profiler.enabled());
  tbb::parallel_for(0, kTasks, [&](int i) {
    ScopedTask task(profiler, i, kind_of(i), i / 4, static_cast<std::uint64_t>(i) * 3);
  });
  const StepTrace trace = profiler.end_step();
  EXPECT_FALSE(profiler.enabled());
  EXPECT_EQ(trace.step, 3);
  ASSERT_EQ(trace.events.size(), static_cast<std::size_t>(kTasks));

  std::vector<int> seen(kTasks, 0);
  std::set<std::int32_t> threads;
  std::map<std::int32_t, std::int64_t> last_start;
  for (const TaskEvent& e : trace.events) {
    ASSERT_GE(e.node, 0);
    ASSERT_LT(e.node, kTasks);
    ++seen[e.node];
    EXPECT_EQ(e.cell, e.node / 4);
    EXPECT_EQ(e.kind, kind_of(e.node));
    EXPECT_EQ(e.particles, static_cast<std::uint64_t>(e.node) * 3);
    EXPECT_LE(e.start_ns, e.end_ns);
    EXPECT_GE(e.start_ns, trace.start_ns);
    EXPECT_LE(e.end_ns, trace.end_ns);
    // Each thread's events come in the order they ran.
    if (last_start.count(e.thread)) {
      EXPECT_GE(e.start_ns, last_start[e.thread]);
    }
    last_start[e.thread] = e.start_ns;
    threads.insert(e.thread);
  }
  EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int n) { return n == 1; }));
  // Thread ids are dense: one per OS thread that ran tasks.
  EXPECT_GE(*threads.begin(), 0);
  EXPECT_LE(threads.size(), static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()));
}

TEST(Profiler, RecordsNothingWhenOff) {
  Profiler profiler;
  EXPECT_FALSE(profiler.enabled());
  { ScopedTask task(profiler, 0, kind_of(0), 0); }
  EXPECT_TRUE(profiler.end_step().events.empty());

  // A step's events are its own: neither the previous step's nor those after end_step.
  profiler.begin_step(1, 1, 0);
  { ScopedTask task(profiler, 1, kind_of(1), 1); }
  {
    ScopedTask discarded(profiler, 2, kind_of(2), 2);
    discarded.discard();
  }
  EXPECT_EQ(profiler.end_step().events.size(), 1u);
  { ScopedTask late(profiler, 3, kind_of(3), 3); }
  profiler.begin_step(2, 1, 0);
  { ScopedTask task(profiler, 4, kind_of(4), 4); }
  const StepTrace second = profiler.end_step(0.5);
  ASSERT_EQ(second.events.size(), 1u);
  EXPECT_EQ(second.events[0].node, 4);
  EXPECT_EQ(second.wall_seconds, 0.5);
}

TEST(Profiler, TicksConvertToSteadyClockTime) {
  Profiler profiler;
  profiler.begin_step(1, 1, 0);
  std::int64_t outer_start = 0, outer_end = 0;
  {
    outer_start = now_ns();
    ScopedTask task(profiler, 0, kind_of(0), 0);
    task.set_particles(42);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  outer_end = now_ns();
  const StepTrace trace = profiler.end_step();
  ASSERT_EQ(trace.events.size(), 1u);
  const TaskEvent& e = trace.events[0];
  EXPECT_EQ(e.particles, 42u);
  const double measured = 1e-9 * static_cast<double>(e.end_ns - e.start_ns);
  EXPECT_GE(measured, 0.020 * 0.99);
  // The event lies inside the steady-clock bracket around it, to the calibration error of
  // ticks against the steady clock (far below 0.2 ms). Only one-sided bounds: a busy machine
  // may preempt the thread between the clock reads, which only widens the bracket.
  EXPECT_GE(static_cast<double>(e.start_ns), static_cast<double>(outer_start) - 2e5);
  EXPECT_LE(static_cast<double>(e.end_ns), static_cast<double>(outer_end) + 2e5);
}

TEST(Profiler, StepTracesPackForGatheringAcrossRanks) {
  StepTrace trace = hand_made({10, 20, 5}, {{0, 1}}).trace;
  trace.rank = 3;
  const std::vector<char> bytes = pack_step_trace(trace);
  const StepTrace back = unpack_step_trace(bytes);
  EXPECT_EQ(back.step, trace.step);
  EXPECT_EQ(back.rank, 3);
  EXPECT_EQ(back.threads, trace.threads);
  EXPECT_EQ(back.start_ns, trace.start_ns);
  EXPECT_EQ(back.end_ns, trace.end_ns);
  EXPECT_EQ(back.wall_seconds, trace.wall_seconds);
  ASSERT_EQ(back.events.size(), trace.events.size());
  for (std::size_t i = 0; i < back.events.size(); ++i) {
    EXPECT_EQ(back.events[i].node, trace.events[i].node);
    EXPECT_EQ(back.events[i].end_ns, trace.events[i].end_ns);
    EXPECT_EQ(back.events[i].particles, trace.events[i].particles);
  }
  EXPECT_THROW(unpack_step_trace(std::span<const char>(bytes.data(), bytes.size() - 1)),
               std::invalid_argument);
  EXPECT_TRUE(unpack_step_trace(pack_step_trace(StepTrace{})).events.empty());
}

TEST(CriticalPath, Chain) {
  const HandMade h = hand_made({1, 2, 3, 4}, {{0, 1}, {1, 2}, {2, 3}});
  EXPECT_DOUBLE_EQ(critical_path(h.graph, std::vector<double>{1, 2, 3, 4}), 10.0);
  EXPECT_EQ(topological_order(h.graph), (std::vector<std::int32_t>{0, 1, 2, 3}));
}

TEST(CriticalPath, Diamond) {
  // 0 -> {1, 2} -> 3: the longer branch (2) counts.
  const HandMade h = hand_made({1, 2, 5, 1}, {{0, 1}, {0, 2}, {1, 3}, {2, 3}});
  EXPECT_DOUBLE_EQ(critical_path(h.graph, std::vector<double>{1, 2, 5, 1}), 7.0);
}

TEST(CriticalPath, FanOutAndDisconnected) {
  // 0 -> {1..5} -> 6, and 7 -> 8 apart from it; edges given in no particular order.
  std::vector<std::pair<int, int>> edges = {{7, 8}};
  for (int i = 5; i >= 1; --i) edges.insert(edges.begin(), {{i, 6}, {0, i}});
  const HandMade h = hand_made({1, 3, 9, 2, 4, 1, 2, 5, 6}, edges);
  EXPECT_DOUBLE_EQ(critical_path(h.graph, std::vector<double>{1, 3, 9, 2, 4, 1, 2, 5, 6}), 12.0);
  // With a long isolated pair it is the pair.
  EXPECT_DOUBLE_EQ(critical_path(h.graph, std::vector<double>{1, 3, 9, 2, 4, 1, 2, 5, 20}), 25.0);
  EXPECT_DOUBLE_EQ(critical_path(GraphRecord{}, std::vector<double>{}), 0.0);
}

TEST(CriticalPath, RejectsCyclesAndBadEdges) {
  GraphRecord cycle = hand_made({1, 1, 1}, {{0, 1}, {1, 2}, {2, 1}}).graph;
  EXPECT_THROW(topological_order(cycle), std::invalid_argument);
  GraphRecord bad = hand_made({1, 1}, {{0, 2}}).graph;
  EXPECT_THROW(critical_path(bad, std::vector<double>{1, 1}), std::invalid_argument);
  EXPECT_THROW(critical_path(bad, std::vector<double>{1}), std::invalid_argument);
}

TEST(Summary, RowHoldsCountsWorkSpanAndEfficiency) {
  // Diamond 0 -> {1, 2} -> 3 with 10, 20, 50, 10 us, plus a task outside the graph.
  HandMade h = hand_made({10, 20, 50, 10}, {{0, 1}, {0, 2}, {1, 3}, {2, 3}});
  h.trace.events.push_back({-1, kind_of(0), -1, 0, 0, h.trace.start_ns, h.trace.start_ns + 5000});
  h.trace.wall_seconds = 100e-6;
  const StepSummary s = summarize(h.trace, h.graph);
  EXPECT_EQ(s.step, 7);
  EXPECT_EQ(s.threads, 2);
  EXPECT_EQ(s.tasks, 5u);
  EXPECT_NEAR(s.work, 95e-6, 1e-12);
  EXPECT_NEAR(s.span, 70e-6, 1e-12);
  EXPECT_NEAR(s.wall, 100e-6, 1e-15);
  EXPECT_NEAR(s.efficiency, 95e-6 / (2 * 100e-6), 1e-9);
  EXPECT_NEAR(s.speedup_bound, 95.0 / 70.0, 1e-9);
  std::size_t counted = 0;
  for (const std::size_t n : s.tasks_per_kind) counted += n;
  EXPECT_EQ(counted, 5u);
  for (std::size_t k = 0; k < task_kinds().size(); ++k) {
    std::size_t expected = 0;
    for (const TaskEvent& e : h.trace.events) expected += static_cast<std::size_t>(e.kind) == k;
    EXPECT_EQ(s.tasks_per_kind[k], expected);
  }

  const std::vector<std::string> header = split(summary_csv_header(), ',');
  std::string row_text = summary_csv_row(s);
  ASSERT_EQ(row_text.back(), '\n');
  row_text.pop_back();
  const std::vector<std::string> row = split(row_text, ',');
  ASSERT_EQ(header.size(), row.size());
  std::map<std::string, std::string> fields;
  for (std::size_t i = 0; i < header.size(); ++i) {
    std::string name = header[i];
    if (!name.empty() && name.back() == '\n') name.pop_back();
    fields[name] = row[i];
  }
  EXPECT_EQ(fields.at("step"), "7");
  EXPECT_EQ(fields.at("threads"), "2");
  EXPECT_EQ(fields.at("rank"), "0");
  EXPECT_EQ(fields.at("tasks"), "5");
  EXPECT_NEAR(std::stod(fields.at("work")), 95e-6, 1e-12);
  EXPECT_NEAR(std::stod(fields.at("span")), 70e-6, 1e-12);
  EXPECT_NEAR(std::stod(fields.at("wall")), 100e-6, 1e-12);
  EXPECT_NEAR(std::stod(fields.at("efficiency")), 0.475, 1e-8);
  EXPECT_NEAR(std::stod(fields.at("speedup_bound")), 95.0 / 70.0, 1e-8);
  long long per_kind = 0;
  for (const TaskKindInfo& info : task_kinds()) {
    per_kind += std::stoll(fields.at("tasks_" + std::string(info.name)));
    EXPECT_TRUE(fields.count("work_" + std::string(info.name)));
  }
  EXPECT_EQ(per_kind, 5);
  EXPECT_EQ(trace_file_stem(42), "step_000042");
}

TEST(ChromeTrace, ParsesWithOneCompleteEventPerTask) {
  HandMade h = hand_made({10, 20, 50, 10}, {{0, 1}, {0, 2}, {1, 3}, {2, 3}});
  StepTrace other_rank = h.trace;
  other_rank.rank = 1;
  const std::vector<StepTrace> ranks = {h.trace, other_rank};
  const nlohmann::json trace = nlohmann::json::parse(chrome_trace_json(ranks));
  ASSERT_TRUE(trace.at("traceEvents").is_array());
  std::set<std::string> kinds;
  for (const TaskKindInfo& info : task_kinds()) kinds.insert(std::string(info.name));

  std::size_t complete = 0;
  std::set<std::pair<int, int>> named_threads, used_threads;
  std::set<int> named_processes;
  for (const nlohmann::json& e : trace["traceEvents"]) {
    const std::string ph = e.at("ph");
    if (ph == "M") {
      if (e["name"] == "thread_name")
        named_threads.insert({e["pid"].get<int>(), e["tid"].get<int>()});
      if (e["name"] == "process_name") named_processes.insert(e["pid"].get<int>());
      continue;
    }
    ASSERT_EQ(ph, "X");
    ++complete;
    const int node = e.at("args").at("node");
    const TaskEvent& source = h.trace.events.at(static_cast<std::size_t>(node));
    EXPECT_EQ(e.at("cat"), std::string(task_kind_info(source.kind).name));
    EXPECT_TRUE(kinds.count(e["cat"]));
    EXPECT_EQ(e.at("name"), h.graph.nodes[static_cast<std::size_t>(node)].name);
    EXPECT_NEAR(e.at("ts").get<double>(), 1e-3 * (source.start_ns - h.trace.start_ns), 1e-9);
    EXPECT_NEAR(e.at("dur").get<double>(), 1e-3 * (source.end_ns - source.start_ns), 1e-9);
    EXPECT_EQ(e.at("tid"), source.thread);
    EXPECT_EQ(e.at("args").at("cell"), source.cell);
    EXPECT_EQ(e.at("args").at("particles"), source.particles);
    used_threads.insert({e.at("pid").get<int>(), e["tid"].get<int>()});
  }
  EXPECT_EQ(complete, 2 * h.trace.events.size());
  EXPECT_EQ(named_processes, (std::set<int>{0, 1}));
  EXPECT_EQ(named_threads, used_threads);
  EXPECT_EQ(trace.at("otherData").at("step"), "7");
  // Perfetto reads displayTimeUnit only ahead of the events.
  EXPECT_EQ(chrome_trace_json(h.trace).rfind("{\"displayTimeUnit\"", 0), 0u);
}

TEST(Dot, HasEveryNodeAndEdge) {
  const HandMade h = hand_made({10, 20, 50, 10}, {{0, 1}, {0, 2}, {1, 3}, {2, 3}});
  for (const std::string& dot : {graph_dot(h.graph), graph_dot(h.graph, &h.trace)}) {
    EXPECT_EQ(dot.rfind("digraph", 0), 0u);
    for (std::size_t i = 0; i < h.graph.nodes.size(); ++i) {
      // Built by appending: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string.
      std::string node = "  n";
      node += std::to_string(i);
      node += " [label=\"";
      node += task_kind_info(h.graph.nodes[i].kind).name;
      node += "\\ncell ";
      node += std::to_string(h.graph.nodes[i].cell);
      EXPECT_NE(dot.find(node), std::string::npos) << node;
    }
    for (const auto& [a, b] : h.graph.edges) {
      std::string edge = "n";
      edge += std::to_string(a);
      edge += " -> n";
      edge += std::to_string(b);
      edge += ";";
      EXPECT_NE(dot.find(edge), std::string::npos) << edge;
    }
  }
  EXPECT_NE(graph_dot(h.graph, &h.trace).find("duration_us=\"50.000\""), std::string::npos);
}

TEST(GraphJson, CarriesNodesEdgesAndDurations) {
  HandMade h = hand_made({10, 20, 50, 10}, {{0, 1}, {0, 2}, {1, 3}, {2, 3}});
  h.graph.add_node(kind_of(0), 9);  // a node that did not run
  const nlohmann::json g = nlohmann::json::parse(graph_json(h.graph, h.trace));
  ASSERT_EQ(g.at("nodes").size(), 5u);
  ASSERT_EQ(g.at("edges").size(), 4u);
  double total = 0.0;
  for (const nlohmann::json& node : g["nodes"]) total += node.at("duration_us").get<double>();
  EXPECT_NEAR(total, 90.0, 1e-9);
  EXPECT_EQ(g["nodes"][4].at("runs"), 0);
  EXPECT_NEAR(g.at("span_seconds").get<double>(), 70e-6, 1e-12);
  EXPECT_EQ(g["edges"][3], (nlohmann::json{2, 3}));
}

// Spins, so that the task takes time on its thread whatever the clock resolution.
void spin_for_ns(std::int64_t ns) {
  const std::int64_t end = now_ns() + ns;
  while (now_ns() < end) {
  }
}

// A real run: a layered lattice of continue_nodes (each node depends on two of the layer
// before) whose bodies spin and record themselves. Writes the files of every step into
// `directory`, as the engine does: the fixture of tests/e2e/trace_tools.py.
void run_lattice(const std::filesystem::path& directory) {
  constexpr int kLayers = 12, kWidth = 10;
  GraphRecord record;
  Profiler profiler;
  tbb::flow::graph graph;
  tbb::flow::broadcast_node<tbb::flow::continue_msg> start(graph);
  std::deque<tbb::flow::continue_node<tbb::flow::continue_msg>> nodes;
  for (int layer = 0; layer < kLayers; ++layer) {
    for (int i = 0; i < kWidth; ++i) {
      const std::int32_t id = record.add_node(kind_of(static_cast<std::size_t>(layer)), i);
      const std::int64_t cost = 10000 + 15000 * ((layer * 7 + i * 3) % 5);
      nodes.emplace_back(graph, [&profiler, id, layer, i, cost](const tbb::flow::continue_msg&) {
        ScopedTask task(profiler, id, kind_of(static_cast<std::size_t>(layer)), i,
                        static_cast<std::uint64_t>(cost / 100));
        spin_for_ns(cost);
      });
      if (layer == 0) {
        tbb::flow::make_edge(start, nodes.back());
        continue;
      }
      for (const int from : {i, (i + 1) % kWidth}) {
        const int before = (layer - 1) * kWidth + from;
        record.add_edge(before, id);
        tbb::flow::make_edge(nodes[static_cast<std::size_t>(before)], nodes.back());
      }
    }
  }

  std::filesystem::create_directories(directory);
  std::string summary = summary_csv_header();
  long long step = 0;
  for (const int threads : {1, 2, 2}) {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, threads);
    ++step;
    profiler.begin_step(step, threads, 0);
    const std::int64_t wall_start = now_ns();
    start.try_put(tbb::flow::continue_msg());
    graph.wait_for_all();
    const StepTrace trace = profiler.end_step(1e-9 * static_cast<double>(now_ns() - wall_start));
    ASSERT_EQ(trace.events.size(), record.nodes.size());

    const StepSummary s = summarize(trace, record);
    // Durations along a dependency chain cannot overlap: the span fits in the wall time,
    // and the threads cannot have worked more than threads x wall.
    EXPECT_LE(s.span, s.wall);
    EXPECT_LE(s.efficiency, 1.0);
    EXPECT_GE(s.span, kLayers * 10000e-9);
    EXPECT_GE(s.speedup_bound, 1.0);
    std::set<std::int32_t> used;
    for (const TaskEvent& e : trace.events) used.insert(e.thread);
    EXPECT_LE(used.size(), static_cast<std::size_t>(threads));

    const std::string stem = trace_file_stem(step);
    io::write_text_file(directory / (stem + ".trace.json"), chrome_trace_json(trace));
    io::write_text_file(directory / (stem + ".dot"), graph_dot(record, &trace));
    io::write_text_file(directory / (stem + ".graph.json"), graph_json(record, trace));
    summary += summary_csv_row(s);
    io::write_text_file(directory / "summary.csv", summary);
  }
}

TEST(TraceFixture, RealGraphRunMeetsTheMeasurementInvariants) {
  // STARDAG_TRACE_FIXTURE=dir keeps the files for tests/e2e/trace_tools.py.
  const char* keep = std::getenv("STARDAG_TRACE_FIXTURE");
  const std::filesystem::path directory =
      keep ? std::filesystem::path(keep)
           : std::filesystem::path(testing::TempDir()) /
                 ("stardag_trace_fixture_" + std::to_string(::getpid()));
  run_lattice(directory);
  for (const char* name :
       {"summary.csv", "step_000001.trace.json", "step_000003.dot", "step_000002.graph.json"}) {
    EXPECT_TRUE(std::filesystem::exists(directory / name)) << name;
  }
  if (!keep) std::filesystem::remove_all(directory);
}

}  // namespace
}  // namespace stardag::tasks
