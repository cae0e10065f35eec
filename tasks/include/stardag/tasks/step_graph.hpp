#pragma once
// The structure of a step's graph: which tasks exist for which cells and the edges between
// them. The engine supplies the bodies; this file only knows the dependencies, as the
// kinds table (task_kinds.hpp) declares them.
#include <functional>

#include "stardag/tasks/task_graph.hpp"

namespace stardag::tasks {

using BodyFactory = std::function<TaskGraph::Body(TaskKind kind, int cell)>;

struct StepGraphOptions {
  bool gravity = false;
  bool hydro = false;
};

// Per top-level cell c: drift(c) -> kick2(c) -> statistics(c) -> time_step(c) -> kick1(c).
// With gravity: drift(c) -> gravity_tree(c) -> gravity_top -> gravity(c) -> kick2(c), the
// top tree joining all cells (every walk may read every cell). With hydro: drift(c) ->
// drifted -> density(c) -> ghost(c) -> ghosted -> force(c) -> kick2(c), and time_step(c) ->
// time_stepped -> limiter(c) -> limited -> kick1(c); the hubs join all cells.
void build_step_graph(TaskGraph& graph, int cells, const StepGraphOptions& options,
                      const BodyFactory& make_body);

}  // namespace stardag::tasks
