#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "stardag/tasks/step_graph.hpp"
#include "stardag/tasks/task_graph.hpp"

namespace stardag::tasks {
namespace {

// reach[a][b]: there is a path a -> b. Also proves the graph acyclic (Kahn's algorithm).
std::vector<std::vector<bool>> reachability(const TaskGraph& g) {
  const std::size_t n = g.size();
  std::vector<std::vector<int>> out(n);
  std::vector<int> indegree(n, 0);
  for (auto [a, b] : g.record().edges) {
    out[a].push_back(b);
    ++indegree[b];
  }
  std::vector<int> order;
  for (std::size_t i = 0; i < n; ++i)
    if (indegree[i] == 0) order.push_back(static_cast<int>(i));
  for (std::size_t k = 0; k < order.size(); ++k)
    for (int b : out[order[k]])
      if (--indegree[b] == 0) order.push_back(b);
  EXPECT_EQ(order.size(), n) << "the graph has a cycle";
  std::vector<std::vector<bool>> reach(n, std::vector<bool>(n, false));
  for (auto it = order.rbegin(); it != order.rend(); ++it) {
    for (int b : out[*it]) {
      reach[*it][b] = true;
      for (std::size_t c = 0; c < n; ++c)
        if (reach[b][c]) reach[*it][c] = true;
    }
  }
  return reach;
}

// Every pair of tasks whose data accesses conflict (the kinds table says what each reads
// and writes, and over which cells) must be ordered by a path from the earlier phase.
// Returns the pairs that are not.
std::vector<std::string> missing_dependencies(const TaskGraph& g) {
  const auto reach = reachability(g);
  std::vector<std::string> missing;
  const auto& nodes = g.record().nodes;
  for (std::size_t a = 0; a < nodes.size(); ++a) {
    for (std::size_t b = 0; b < nodes.size(); ++b) {
      const TaskKindInfo& ka = task_kind_info(nodes[a].kind);
      const TaskKindInfo& kb = task_kind_info(nodes[b].kind);
      if (ka.phase >= kb.phase) continue;
      const bool same_cell = nodes[a].cell == nodes[b].cell;
      const std::uint32_t b_reads_of_a = kb.reads_all | (same_cell ? kb.reads : 0u);
      const std::uint32_t a_reads_of_b = ka.reads_all | (same_cell ? ka.reads : 0u);
      const bool raw = ka.writes & b_reads_of_a;
      const bool waw = same_cell && (ka.writes & kb.writes);
      const bool war = a_reads_of_b & kb.writes;
      if ((raw || waw || war) && !reach[a][b])
        missing.push_back(std::string(ka.name) + "(" + std::to_string(nodes[a].cell) + ") -> " +
                          std::string(kb.name) + "(" + std::to_string(nodes[b].cell) + ")");
    }
  }
  return missing;
}

TaskGraph::Body counting_body(std::atomic<int>& sequence, std::vector<int>& when, int slot) {
  return [&sequence, &when, slot] {
    when[slot] = sequence++;
    return std::uint64_t{1};
  };
}

StepGraphOptions options(bool gravity, bool hydro) {
  StepGraphOptions o;
  o.gravity = gravity;
  o.hydro = hydro;
  return o;
}

TaskGraph::Body no_work(TaskKind, int) {
  return [] { return std::uint64_t{0}; };
}

TaskGraph::Start no_message(TaskKind, int) {
  return [](TaskGraph::Done done) {
    done();
    return std::uint64_t{0};
  };
}

TEST(StepGraph, HasEveryDependencyTheKindsDeclareAndNoCycle) {
  Profiler profiler;
  TaskGraph g(profiler);
  build_step_graph(g, 6, options(true, false),
                   [](TaskKind, int) { return TaskGraph::Body([] { return 0ull; }); });
  EXPECT_EQ(g.size(), 6u * 7u + 1u);
  const auto missing = missing_dependencies(g);
  EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
}

TEST(StepGraph, WithSphEveryDependencyHoldsAndNoCycle) {
  for (const bool gravity : {false, true}) {
    Profiler profiler;
    TaskGraph g(profiler);
    build_step_graph(g, 6, options(gravity, true),
                     [](TaskKind, int) { return TaskGraph::Body([] { return 0ull; }); });
    // Per cell: 5 of the step, 4 of SPH (+2 of gravity); 4 hubs (+ the top tree).
    EXPECT_EQ(g.size(), gravity ? 6u * 11u + 5u : 6u * 9u + 4u);
    const auto missing = missing_dependencies(g);
    EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
  }
}

// A rank's graph with copies of two other ranks' cells: the exchange nodes must order every
// import before its readers and every send after the tasks that make what it carries.
// (Peers are numbered apart from the cells: the checker tells cells by number.)
TEST(StepGraph, DistributedEveryDependencyHoldsAndNoCycle) {
  for (const bool gravity : {false, true}) {
    Profiler profiler;
    TaskGraph g(profiler);
    StepGraphOptions o = options(gravity, true);
    o.local = {1, 1, 0, 0, 1, 0};
    o.peers = {{10, {0, 1}, {2, 3}}, {11, {1, 4}, {5}}};
    build_step_graph(g, 6, o, no_work, no_message);
    // 3 local cells x (5 + 4 SPH + 2 gravity), 4 hubs (+ top and 3 copy trees), 2 peers x 9.
    EXPECT_EQ(g.size(), gravity ? 3u * 11u + 5u + 3u + 18u : 3u * 9u + 4u + 18u);
    // The kinds table says sends read every cell: they read only the cells they carry, and
    // never the copies the imports write.
    std::vector<std::string> missing;
    for (const std::string& m : missing_dependencies(g)) {
      const std::size_t arrow = m.find(" -> ");
      const std::string before = m.substr(0, arrow), after = m.substr(arrow + 4);
      const int cell = std::stoi(before.substr(before.find('(') + 1));
      const int target = std::stoi(after.substr(after.find('(') + 1));
      bool real = true;
      if (after.starts_with("send_")) {
        real = before.starts_with("import_") ? false : true;
        for (const auto& peer : o.peers)
          if (peer.peer == target && !before.starts_with("import_"))
            real = std::find(peer.send_cells.begin(), peer.send_cells.end(), cell) !=
                   peer.send_cells.end();
      }
      if (before.starts_with("send_") && after.starts_with("import_")) real = false;
      if (real) missing.push_back(m);
    }
    std::string all;
    for (const auto& m : missing) all += m + "; ";
    EXPECT_TRUE(missing.empty()) << missing.size() << " missing: " << all;
    for (int run = 0; run < 3; ++run) g.run();  // messages complete at once: no deadlock
  }
}

TEST(StepGraph, TheCheckerFindsAMissingEdgeBetweenSphCells) {
  // Force reads every cell's densities: without the ghosted hub, ghost(1) -> force(0) is
  // unordered.
  Profiler profiler;
  TaskGraph g(profiler);
  const int ghost0 = g.add(TaskKind::ghost, 0, nullptr);
  const int ghost1 = g.add(TaskKind::ghost, 1, nullptr);
  const int force0 = g.add(TaskKind::force, 0, nullptr);
  g.depend(ghost0, force0);
  (void)ghost1;
  const auto missing = missing_dependencies(g);
  EXPECT_EQ(missing, (std::vector<std::string>{"ghost(1) -> force(0)"}));
}

TEST(StepGraph, TheCheckerFindsAMissingEdge) {
  Profiler profiler;
  TaskGraph g(profiler);
  const int drift = g.add(TaskKind::drift, 0, nullptr);
  const int kick2 = g.add(TaskKind::kick2, 0, nullptr);
  const int kick1 = g.add(TaskKind::kick1, 0, nullptr);
  g.depend(kick2, kick1);
  (void)drift;  // drift -> kick2 is missing: kick2 would overwrite velocities drift reads
  const auto missing = missing_dependencies(g);
  // Both kicks overwrite the velocities drift reads.
  EXPECT_EQ(missing, (std::vector<std::string>{"drift(0) -> kick2(0)", "drift(0) -> kick1(0)"}));
}

TEST(StepGraph, RunsEveryTaskAfterItsPredecessorsOnManyThreads) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  std::atomic<int> sequence{0};
  const int cells = 50;
  std::vector<int> when(cells * 7 + 1, -1);
  Profiler profiler;
  TaskGraph g(profiler);
  int slot = 0;
  build_step_graph(g, cells, options(true, false),
                   [&](TaskKind, int) { return counting_body(sequence, when, slot++); });
  for (int repeat = 0; repeat < 3; ++repeat) {  // the graph re-arms itself
    sequence = 0;
    profiler.begin_step(repeat, 2, 0);
    g.run();
    const StepTrace& trace = profiler.end_step();
    for (int w : when) EXPECT_GE(w, 0);
    for (auto [a, b] : g.record().edges) EXPECT_LT(when[a], when[b]);
    ASSERT_EQ(trace.events.size(), g.size());
    std::vector<TaskEvent> by_node(g.size());
    for (const TaskEvent& e : trace.events) by_node[e.node] = e;
    for (auto [a, b] : g.record().edges) EXPECT_LE(by_node[a].end_ns, by_node[b].start_ns);
  }
}

TEST(TaskGraph, ATaskThatThrowsEndsTheRunWithItsError) {
  Profiler profiler;
  TaskGraph g(profiler);
  int after = 0;
  const int bad = g.add(TaskKind::drift, 0, []() -> std::uint64_t {
    throw std::runtime_error("particle 42 cannot converge");
  });
  const int next = g.add(TaskKind::kick2, 0, [&] {
    ++after;
    return std::uint64_t{0};
  });
  g.depend(bad, next);
  EXPECT_THROW(
      {
        try {
          g.run();
        } catch (const std::runtime_error& e) {
          EXPECT_STREQ(e.what(), "particle 42 cannot converge");
          throw;
        }
      },
      std::runtime_error);
  EXPECT_EQ(after, 0);                        // nothing runs on after a failure
  EXPECT_THROW(g.run(), std::runtime_error);  // and the graph can run again
}

TEST(TaskGraph, HubsJoinWithoutWork) {
  Profiler profiler;
  TaskGraph g(profiler);
  std::atomic<int> done{0};
  std::vector<int> first, second;
  const int hub = g.add_hub(TaskKind::drifted);
  for (int i = 0; i < 8; ++i) {
    first.push_back(g.add(TaskKind::drift, i, [&] {
      ++done;
      return std::uint64_t{1};
    }));
    g.depend(first.back(), hub);
  }
  int seen_at_second = -1;
  const int after = g.add(TaskKind::kick2, 0, [&] {
    seen_at_second = done.load();
    return std::uint64_t{1};
  });
  g.depend(hub, after);
  g.run();
  EXPECT_EQ(seen_at_second, 8);
  EXPECT_EQ(g.record().edges.size(), 9u);
}

}  // namespace
}  // namespace stardag::tasks
