#include "stardag/tasks/task_graph.hpp"

#include <cassert>
#include <stdexcept>
#include <string>

namespace stardag::tasks {

using tbb::flow::continue_msg;

// A message node is two flow nodes: a continue_node that waits for all predecessors (an
// async_node alone would fire once per predecessor), then an async_node whose gateway keeps
// wait_for_all waiting until done() and releases the successors from whichever thread calls
// it. The async_node's default policy is lightweight: start runs within the joining task.
struct TaskGraph::MessageNode {
  using Async = tbb::flow::async_node<continue_msg, continue_msg>;

  MessageNode(TaskGraph& owner_graph, int node_id, Start start_message)
      : owner(owner_graph),
        id(node_id),
        start(std::move(start_message)),
        join(owner_graph.graph_, [](const continue_msg&) { return continue_msg(); }),
        async(owner_graph.graph_, tbb::flow::unlimited,
              [this](const continue_msg&, Async::gateway_type&) { owner.start_message(*this); }) {
    tbb::flow::make_edge(join, async);
  }

  TaskGraph& owner;
  const int id;
  Start start;
  tbb::flow::continue_node<continue_msg> join;
  Async async;
  // The run whose done() is awaited, 0 when none: a late or repeated done() is ignored.
  std::atomic<std::uint64_t> armed{0};
  // Start's return and done() may come in either order; the second to arrive finishes.
  std::atomic<int> arrivals{0};
  std::atomic<bool> traced{false};
  std::uint64_t items = 0;
  Profiler::Tick start_tick = 0;
  Profiler::Tick done_tick = 0;
};

TaskGraph::TaskGraph(Profiler& profiler, const KindTable& kinds)
    : profiler_(profiler), kinds_(kinds), start_(graph_) {}
TaskGraph::~TaskGraph() = default;

int TaskGraph::add(TaskKind kind, int cell, Body body) {
  assert(!connected_ && "tasks are added before the first run");
  const int id = record_.add_node(kind, cell, -1, default_node_name(kinds_.info(kind).name, cell));
  bodies_.push_back(std::move(body));
  predecessors_.push_back(0);
  auto& node =
      flow_nodes_.emplace_back(graph_, [this, id](const tbb::flow::continue_msg&) { execute(id); });
  inputs_.push_back(&node);
  outputs_.push_back(&node);
  return id;
}

int TaskGraph::add_hub(TaskKind kind) { return add(kind, -1, nullptr); }

int TaskGraph::add_message(TaskKind kind, int cell, Start start) {
  assert(!connected_ && "tasks are added before the first run");
  assert(start && "a message node needs a start");
  const int id = record_.add_node(kind, cell, -1, default_node_name(kinds_.info(kind).name, cell));
  bodies_.push_back(nullptr);
  predecessors_.push_back(0);
  auto& node =
      *message_nodes_.emplace_back(std::make_unique<MessageNode>(*this, id, std::move(start)));
  inputs_.push_back(&node.join);
  // The async_node's own sender interface refuses successors: they go on its port.
  outputs_.push_back(&tbb::flow::output_port<0>(node.async));
  return id;
}

void TaskGraph::depend(int before, int after) {
  const auto missing = [this](int id) {
    return id < 0 || static_cast<std::size_t>(id) >= inputs_.size();
  };
  if (missing(before) || missing(after))
    throw std::out_of_range("TaskGraph::depend: no node " +
                            std::to_string(missing(before) ? before : after));
  tbb::flow::make_edge(*outputs_[before], *inputs_[after]);
  record_.add_edge(before, after);
  ++predecessors_[after];
}

void TaskGraph::note_failure(std::exception_ptr failure) {
  std::lock_guard lock(failure_mutex_);
  if (!failure_) failure_ = std::move(failure);
  failed_.store(true, std::memory_order_relaxed);
}

void TaskGraph::execute(int id) {
  if (failed_.load(std::memory_order_relaxed)) return;
  const NodeInfo& node = record_.nodes[id];
  ScopedTask task(profiler_, id, node.kind, node.cell);
  try {
    const std::uint64_t particles = bodies_[id] ? bodies_[id]() : 0;
    if (particles == 0)
      task.discard();
    else
      task.set_particles(particles);
  } catch (...) {
    task.discard();
    note_failure(std::current_exception());
  }
}

// No failed_ check: the peer waits for this message whatever happened here.
void TaskGraph::start_message(MessageNode& node) {
  const std::uint64_t run = runs_;
  node.async.gateway().reserve_wait();
  const bool traced = profiler_.enabled();
  node.traced.store(traced, std::memory_order_relaxed);
  node.start_tick = traced ? Profiler::tick() : 0;
  node.items = 0;
  node.arrivals.store(0, std::memory_order_relaxed);
  node.armed.store(run, std::memory_order_release);
  MessageNode* const m = &node;
  // Two words: std::function keeps it inline, no allocation per message.
  const Done done = [m, run] {
    std::uint64_t expected = run;
    if (!m->armed.compare_exchange_strong(expected, 0, std::memory_order_acq_rel)) return;
    m->done_tick = m->traced.load(std::memory_order_relaxed) ? Profiler::tick() : 0;
    m->owner.arrive(*m);
  };
  try {
    node.items = node.start(done);
  } catch (...) {
    note_failure(std::current_exception());
    node.traced.store(false, std::memory_order_relaxed);
    // The message may never have been handed over: do not wait for its done().
    done();
  }
  arrive(node);
}

void TaskGraph::arrive(MessageNode& node) {
  if (node.arrivals.fetch_add(1, std::memory_order_acq_rel) == 0) return;
  if (node.traced.load(std::memory_order_relaxed)) {
    const NodeInfo& info = record_.nodes[node.id];
    profiler_.record(node.id, info.kind, info.cell, node.items, node.start_tick, node.done_tick);
  }
  // Successors first, then the reservation: wait_for_all must not see the graph idle between.
  auto& gateway = node.async.gateway();
  gateway.try_put(continue_msg());
  gateway.release_wait();
}

void TaskGraph::run() {
  if (!connected_) {
    // Tasks without predecessors hang off the start node.
    for (std::size_t id = 0; id < record_.nodes.size(); ++id)
      if (predecessors_[id] == 0) tbb::flow::make_edge(start_, *inputs_[id]);
    connected_ = true;
  }
  ++runs_;
  failed_ = false;
  failure_ = nullptr;
  start_.try_put(tbb::flow::continue_msg());
  graph_.wait_for_all();
  if (failure_) std::rethrow_exception(failure_);
}

}  // namespace stardag::tasks
