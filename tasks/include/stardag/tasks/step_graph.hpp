#pragma once
// The structure of a step's graph: which tasks exist for which cells and the edges between
// them, as the kinds table (task_kinds.hpp) declares them: the engine's step and every kind
// of the modules that are on. The engine supplies the bodies; this file only knows the
// dependencies.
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
  // Per module of the kinds table (KindTable::modules()), whether it is on: only its kinds'
  // tasks are in the graph. Empty: none is.
  std::vector<char> modules_on;
  // Distributed runs: which cells are this rank's (empty: all); the others are copies, which
  // get only the tasks of kinds `on_copies`, and are refreshed by the exchanges.
  std::vector<char> local;
  std::vector<PeerExchange> peers;
};

// The tasks of every kind in the graph (all but sort, which runs at rebuilds), in step order:
// per cell (this rank's, and the copies for kinds on copies), per peer, or one; their bodies
// from `make_body(kind, cell)` (per peer: cell = the peer's rank; one per step: cell = -1;
// hubs have none), messages from `make_message(kind, peer)`. Then an edge for every ordering
// the table declares, joined as KindSpec says. Receives have no predecessors: they are posted
// as the step starts.
void build_step_graph(TaskGraph& graph, int cells, const KindTable& kinds,
                      const StepGraphOptions& options, const BodyFactory& make_body,
                      const MessageFactory& make_message = nullptr);

}  // namespace stardag::tasks
