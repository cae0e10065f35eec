#pragma once
// The structure of a step's graph: which tasks exist for which cells and the edges between
// them. The engine supplies the bodies; this file only knows the dependencies, as the
// kinds table (task_kinds.hpp) declares them.
#include <functional>

#include "stardag/tasks/task_graph.hpp"

namespace stardag::tasks {

using BodyFactory = std::function<TaskGraph::Body(TaskKind kind, int cell)>;
// Message nodes (send_*, receive_*) of the exchange with rank `peer`.
using MessageFactory = std::function<TaskGraph::Start(TaskKind kind, int peer)>;

// The halo exchange with one other rank.
struct PeerExchange {
  int peer = 0;                    // its rank
  std::vector<int> send_cells;     // this rank's cells it holds copies of
  std::vector<int> receive_cells;  // the cells here that are copies of its cells
};

struct StepGraphOptions {
  bool gravity = false;
  bool hydro = false;
  // Distributed runs: which cells are this rank's (empty: all); the others are copies, which
  // get no tasks of their own but the gravity trees, and are refreshed by the exchanges.
  std::vector<char> local;
  std::vector<PeerExchange> peers;
};

// Per top-level cell c: drift(c) -> kick2(c) -> statistics(c) -> time_step(c) -> kick1(c).
// With gravity: drift(c) -> gravity_tree(c) -> gravity_top -> gravity(c) -> kick2(c), the
// top tree joining all cells (every walk may read every cell). With hydro: drift(c) ->
// drifted -> density(c) -> ghost(c) -> ghosted -> force(c) -> kick2(c), and time_step(c) ->
// time_stepped -> limiter(c) -> limited -> kick1(c); the hubs join all cells.
// Per peer: send_positions after the drifts of its send cells, receive_positions ->
// import_positions -> drifted (and the gravity trees of the copies); with hydro also
// send_densities after their ghosts, receive_densities -> import_densities -> ghosted, and
// send_bins after their time steps, receive_bins -> import_bins -> time_stepped. Receives
// have no predecessors (posted as the step starts); the task bodies of import_* and of the
// copies' gravity trees come from `make_body(kind, cell)` (import_*: cell = peer rank).
void build_step_graph(TaskGraph& graph, int cells, const StepGraphOptions& options,
                      const BodyFactory& make_body, const MessageFactory& make_message = nullptr);

}  // namespace stardag::tasks
