#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "stardag/modules/registry.hpp"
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
std::vector<std::string> missing_dependencies(const TaskGraph& g,
                                              const KindTable& table = kind_table()) {
  const auto reach = reachability(g);
  std::vector<std::string> missing;
  const auto& nodes = g.record().nodes;
  for (std::size_t a = 0; a < nodes.size(); ++a) {
    for (std::size_t b = 0; b < nodes.size(); ++b) {
      const TaskKindInfo& ka = table.info(nodes[a].kind);
      const TaskKindInfo& kb = table.info(nodes[b].kind);
      if (ka.phase >= kb.phase) continue;
      const bool same_cell = nodes[a].cell == nodes[b].cell;
      const std::uint64_t b_reads_of_a = kb.reads_all | (same_cell ? kb.reads : 0u);
      const std::uint64_t a_reads_of_b = ka.reads_all | (same_cell ? ka.reads : 0u);
      // An atomic maximum into every cell conflicts with every other kind's access anywhere.
      const std::uint64_t a_writes_of_b = (same_cell ? ka.writes : 0u) | ka.max_writes_all;
      const std::uint64_t b_writes_of_a = (same_cell ? kb.writes : 0u) | kb.max_writes_all;
      const bool raw =
          (ka.writes & b_reads_of_a) || (ka.max_writes_all & (kb.reads | kb.reads_all));
      const bool waw = a_writes_of_b & (kb.writes | kb.max_writes_all);
      const bool war = (a_reads_of_b & kb.writes) || ((ka.reads | ka.reads_all) & b_writes_of_a);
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

const KindTable& kinds() { return ::stardag::step_kinds(); }

StepGraphOptions options(bool gravity, bool hydro) {
  StepGraphOptions o;
  for (const std::string& module : kinds().modules())
    o.modules_on.push_back(module == "gravity" ? gravity : module == "hydro" ? hydro : false);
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
  build_step_graph(g, 6, kinds(), options(true, false),
                   [](TaskKind, int) { return TaskGraph::Body([] { return 0ull; }); });
  EXPECT_EQ(g.size(), 6u * 7u + 1u);
  const auto missing = missing_dependencies(g);
  EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
}

TEST(StepGraph, WithSphEveryDependencyHoldsAndNoCycle) {
  for (const bool gravity : {false, true}) {
    Profiler profiler;
    TaskGraph g(profiler);
    build_step_graph(g, 6, kinds(), options(gravity, true),
                     [](TaskKind, int) { return TaskGraph::Body([] { return 0ull; }); });
    // Per cell: 5 of the step, 4 of SPH (+2 of gravity); 4 hubs (+ the top tree).
    EXPECT_EQ(g.size(), gravity ? 6u * 11u + 5u : 6u * 9u + 4u);
    const auto missing = missing_dependencies(g);
    EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
  }
}

// The example spawning module (listed only in runs that turn it on, ModuleEntry::listed): its
// kind sits at after_kick2, and with SPH (and gravity) every dependency holds, on one rank
// and with copies.
TEST(StepGraph, WithTheExampleSpawningModuleEveryDependencyHolds) {
  const KindTable& table = ::stardag::run_kinds({true, true, true});
  EXPECT_LT(table.info(table.engine().kick2).phase, table.info(table.find("example_spawn")).phase);
  EXPECT_LT(table.info(table.find("example_spawn")).phase,
            table.info(table.engine().statistics).phase);
  for (const bool gravity : {false, true}) {
    Profiler profiler;
    TaskGraph g(profiler);
    StepGraphOptions o;
    for (const std::string& module : table.modules())
      o.modules_on.push_back(module == "gravity" ? gravity : true);
    build_step_graph(g, 6, table, o, no_work, no_message);
    EXPECT_EQ(g.size(), gravity ? 6u * 12u + 5u : 6u * 10u + 4u);
    const auto missing = missing_dependencies(g);
    EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
  }
  ::stardag::step_kinds();  // the default table back for the other tests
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
    build_step_graph(g, 6, kinds(), o, no_work, no_message);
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
  const int ghost0 = g.add(::stardag::test_kinds::kind("ghost"), 0, nullptr);
  const int ghost1 = g.add(::stardag::test_kinds::kind("ghost"), 1, nullptr);
  const int force0 = g.add(::stardag::test_kinds::kind("force"), 0, nullptr);
  g.depend(ghost0, force0);
  (void)ghost1;
  const auto missing = missing_dependencies(g);
  EXPECT_EQ(missing, (std::vector<std::string>{"ghost(1) -> force(0)"}));
}

TEST(StepGraph, TheCheckerFindsAMissingEdge) {
  Profiler profiler;
  TaskGraph g(profiler);
  const int drift = g.add(::stardag::test_kinds::kind("drift"), 0, nullptr);
  const int kick2 = g.add(::stardag::test_kinds::kind("kick2"), 0, nullptr);
  const int kick1 = g.add(::stardag::test_kinds::kind("kick1"), 0, nullptr);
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
  build_step_graph(g, cells, kinds(), options(true, false),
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
  const int bad = g.add(::stardag::test_kinds::kind("drift"), 0, []() -> std::uint64_t {
    throw std::runtime_error("particle 42 cannot converge");
  });
  const int next = g.add(::stardag::test_kinds::kind("kick2"), 0, [&] {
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
  const int hub = g.add_hub(::stardag::test_kinds::kind("drifted"));
  for (int i = 0; i < 8; ++i) {
    first.push_back(g.add(::stardag::test_kinds::kind("drift"), i, [&] {
      ++done;
      return std::uint64_t{1};
    }));
    g.depend(first.back(), hub);
  }
  int seen_at_second = -1;
  const int after = g.add(::stardag::test_kinds::kind("kick2"), 0, [&] {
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

namespace stardag::tasks {
namespace {

// A module's kinds as a test declares them: one per cell at `point`, after `after`.
ModuleKinds one_kind(std::string module, std::string name, std::string point,
                     std::vector<std::string> after = {"drift"}) {
  return {.module = std::move(module),
          .kinds = {{.name = std::move(name),
                     .description = "a test's kind",
                     .point = std::move(point),
                     .after = std::move(after)}}};
}

// The message of the internal error building the table throws.
std::string table_error(const std::vector<ModuleKinds>& modules) {
  try {
    KindTable table(modules);
  } catch (const std::logic_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(KindTable, PlacesAModulesKindsAtTheirPointInStepOrder) {
  const std::vector<ModuleKinds> modules = {
      one_kind("a", "early", "after_drifts"),
      one_kind("b", "late", "after_time_steps", {"time_step"})};
  const KindTable table(modules);
  const auto phase = [&](std::string_view name) { return table.info(table.find(name)).phase; };
  EXPECT_LT(phase("import_positions"), phase("early"));
  EXPECT_LT(phase("early"), phase("kick2"));
  EXPECT_LT(phase("time_step"), phase("late"));
  EXPECT_LT(phase("late"), phase("kick1"));
  EXPECT_EQ(table.info(table.find("late")).module, 1);
  for (std::size_t k = 0; k < table.size(); ++k)  // a kind is its row
    EXPECT_EQ(static_cast<std::size_t>(table.all()[k].kind), k);
}

TEST(KindTable, AModuleRegisteredTwiceIsAnInternalError) {
  const std::string error = table_error(
      {one_kind("a", "first", "after_drifts"), one_kind("a", "second", "after_drifts")});
  EXPECT_NE(error.find("internal"), std::string::npos) << error;
  EXPECT_NE(error.find("module a is registered twice"), std::string::npos) << error;
}

TEST(KindTable, AKindAtAnUnknownPointIsAnInternalError) {
  const std::string error = table_error({one_kind("a", "lost", "after_lunch")});
  EXPECT_NE(error.find("internal"), std::string::npos) << error;
  EXPECT_NE(error.find("unknown point 'after_lunch'"), std::string::npos) << error;
}

TEST(KindTable, ADuplicateNameAnUnknownKindOrABackwardOrderIsAnInternalError) {
  EXPECT_NE(table_error({one_kind("a", "drift", "after_drifts")}).find("declared twice"),
            std::string::npos);
  EXPECT_NE(table_error({one_kind("a", "x", "after_drifts", {"nothing"})}).find("unknown kind"),
            std::string::npos);
  // A kind before kick2 cannot follow the time steps, which come later in the step.
  EXPECT_NE(table_error({one_kind("a", "x", "before_kick2", {"time_step"})}).find("later"),
            std::string::npos);
}

// The engine's modules and a module with a kind of its own: the builder joins it as declared
// and the proof covers it.
TEST(KindTable, AModulesKindIsInTheGraphOnlyWhenItIsOn) {
  std::vector<ModuleKinds> modules = {::stardag::modules::hydro_kinds(),
                                      ::stardag::modules::gravity_kinds()};
  ModuleKinds extra = one_kind("extra", "extra_work", "before_kick2", {"force"});
  extra.kinds[0].before = {"kick2"};
  extra.kinds[0].reads = kHydroForces;
  extra.kinds[0].writes = kHydroForces;
  modules.push_back(extra);
  const KindTable table(modules);
  for (const bool on : {false, true}) {
    Profiler profiler;
    TaskGraph g(profiler, table);
    StepGraphOptions o;
    o.modules_on = {1, 1, on ? char{1} : char{0}};
    build_step_graph(g, 4, table, o, no_work, no_message);
    std::size_t extras = 0;
    for (const auto& node : g.record().nodes) extras += node.kind == table.find("extra_work");
    EXPECT_EQ(extras, on ? 4u : 0u);
    // force(c) -> extra_work(c) -> kick2(c), cell by cell.
    std::vector<std::pair<int, int>> edges(g.record().edges.begin(), g.record().edges.end());
    const auto& nodes = g.record().nodes;
    std::size_t joined = 0;
    for (auto [a, b] : edges)
      joined += nodes[a].kind == table.find("extra_work") && nodes[b].kind == table.find("kick2") &&
                nodes[a].cell == nodes[b].cell;
    EXPECT_EQ(joined, on ? 4u : 0u);
    const auto missing = missing_dependencies(g, table);
    EXPECT_TRUE(missing.empty()) << missing.size() << " missing, e.g. " << missing.front();
  }
}

}  // namespace
}  // namespace stardag::tasks
