#pragma once
// A plain description of a step's task graph, filled by the graph builder at each rebuild:
// what the profiler's writers draw (DOT), replay (graph JSON) and measure the critical path of.
// Node ids are the indices into `nodes` and are what ScopedTask records as `node`.
#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "stardag/tasks/task_kinds.hpp"

namespace stardag::tasks {

struct NodeInfo {
  TaskKind kind{};
  std::int32_t cell = -1;        // -1 for nodes of no cell (hubs of the whole step)
  std::int32_t other_cell = -1;  // the second cell of a pair task
  std::string name;              // e.g. "kick 12"; add_node makes one when empty
};

struct GraphRecord {
  std::vector<NodeInfo> nodes;
  // (from, to): `to` may start only after `from` has finished.
  std::vector<std::pair<std::int32_t, std::int32_t>> edges;

  std::int32_t add_node(TaskKind kind, std::int32_t cell, std::int32_t other_cell = -1,
                        std::string name = {});
  void add_edge(std::int32_t from, std::int32_t to) { edges.emplace_back(from, to); }
  void clear() {
    nodes.clear();
    edges.clear();
  }
};

// "kick 12", "density 3-7" (pair), "ghost_hub" (no cell).
std::string default_node_name(std::string_view kind_name, std::int32_t cell,
                              std::int32_t other_cell = -1);

// Node ids in an order where every edge points forward (Kahn; among ready nodes the smallest
// id first, so the order is deterministic). Throws std::invalid_argument on an edge to a
// missing node or on a cycle, naming a node on it.
std::vector<std::int32_t> topological_order(const GraphRecord& graph);

// Longest path through the graph where node i weighs weights[i] (weights.size() must be
// nodes.size()): the span of the step when the weights are measured task durations.
double critical_path(const GraphRecord& graph, std::span<const double> weights);

}  // namespace stardag::tasks
