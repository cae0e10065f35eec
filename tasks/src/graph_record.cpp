#include "stardag/tasks/graph_record.hpp"

#include <algorithm>
#include <functional>
#include <queue>
#include <stdexcept>

namespace stardag::tasks {
namespace {

// Successor lists in compressed form: two allocations, whatever the graph size.
struct Successors {
  std::vector<std::int32_t> first;  // successors of v: targets[first[v] .. first[v + 1])
  std::vector<std::int32_t> targets;
  std::vector<std::int32_t> in_degree;
};

Successors successors_of(const GraphRecord& graph) {
  const auto n = static_cast<std::int32_t>(graph.nodes.size());
  Successors s{std::vector<std::int32_t>(n + 1, 0), std::vector<std::int32_t>(graph.edges.size()),
               std::vector<std::int32_t>(n, 0)};
  for (const auto& [from, to] : graph.edges) {
    if (from < 0 || from >= n || to < 0 || to >= n) {
      throw std::invalid_argument("task graph: edge " + std::to_string(from) + " -> " +
                                  std::to_string(to) + " names a node outside 0.." +
                                  std::to_string(n - 1));
    }
    ++s.first[from + 1];
    ++s.in_degree[to];
  }
  for (std::int32_t i = 0; i < n; ++i) s.first[i + 1] += s.first[i];
  std::vector<std::int32_t> fill(s.first.begin(), s.first.end() - 1);
  for (const auto& [from, to] : graph.edges) s.targets[fill[from]++] = to;
  return s;
}

std::vector<std::int32_t> topological_order(const GraphRecord& graph, const Successors& s) {
  const auto n = static_cast<std::int32_t>(graph.nodes.size());
  std::vector<std::int32_t> in_degree = s.in_degree;
  std::priority_queue<std::int32_t, std::vector<std::int32_t>, std::greater<>> ready;
  for (std::int32_t i = 0; i < n; ++i) {
    if (in_degree[i] == 0) ready.push(i);
  }
  std::vector<std::int32_t> order;
  order.reserve(n);
  while (!ready.empty()) {
    const std::int32_t v = ready.top();
    ready.pop();
    order.push_back(v);
    for (std::int32_t k = s.first[v]; k < s.first[v + 1]; ++k) {
      if (--in_degree[s.targets[k]] == 0) ready.push(s.targets[k]);
    }
  }
  if (static_cast<std::int32_t>(order.size()) != n) {
    const auto stuck =
        std::find_if(in_degree.begin(), in_degree.end(), [](std::int32_t d) { return d > 0; });
    const auto id = static_cast<std::size_t>(stuck - in_degree.begin());
    throw std::invalid_argument("task graph has a cycle through node " + std::to_string(id) + " (" +
                                graph.nodes[id].name + ")");
  }
  return order;
}

}  // namespace

std::string default_node_name(std::string_view kind_name, std::int32_t cell,
                              std::int32_t other_cell) {
  std::string name(kind_name);
  if (cell >= 0) {
    name += ' ';
    name += std::to_string(cell);
  }
  if (other_cell >= 0) {
    name += '-';
    name += std::to_string(other_cell);
  }
  return name;
}

std::int32_t GraphRecord::add_node(TaskKind kind, std::int32_t cell, std::int32_t other_cell,
                                   std::string name) {
  if (name.empty()) name = default_node_name(task_kind_info(kind).name, cell, other_cell);
  nodes.push_back({kind, cell, other_cell, std::move(name)});
  return static_cast<std::int32_t>(nodes.size() - 1);
}

std::vector<std::int32_t> topological_order(const GraphRecord& graph) {
  return topological_order(graph, successors_of(graph));
}

double critical_path(const GraphRecord& graph, std::span<const double> weights) {
  if (weights.size() != graph.nodes.size()) {
    throw std::invalid_argument("critical_path: " + std::to_string(weights.size()) +
                                " weights for " + std::to_string(graph.nodes.size()) + " nodes");
  }
  const Successors s = successors_of(graph);
  // In topological order a node's earliest start is final before it is read.
  std::vector<double> start(graph.nodes.size(), 0.0);
  double span = 0.0;
  for (const std::int32_t v : topological_order(graph, s)) {
    const double finish = start[v] + weights[v];
    span = std::max(span, finish);
    for (std::int32_t k = s.first[v]; k < s.first[v + 1]; ++k) {
      start[s.targets[k]] = std::max(start[s.targets[k]], finish);
    }
  }
  return span;
}

}  // namespace stardag::tasks
