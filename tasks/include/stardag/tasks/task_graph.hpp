#pragma once
// A step's dependency graph over oneTBB flow graph: one continue_node per task, edges for the
// data dependencies only. The graph is built at a rebuild and run again every step until the
// next one (a continue_node re-arms after firing). A task body returns how many particles it
// worked on; bodies of cells with nothing active return 0 at once and leave no trace event.
//
// A message node (add_message) stands for an MPI message: when its predecessors are done it
// starts the message (packs and hands it to the MessageThread, returning at once), and its
// successors start once the message has completed, whenever that is; no worker waits for it.
// Its trace event spans start to completion, on the row of the thread that completed it
// (the message thread, unless the message was done before its start returned).
#include <tbb/flow_graph.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "stardag/tasks/graph_record.hpp"
#include "stardag/tasks/profiler.hpp"
#include "stardag/tasks/task_kinds.hpp"

namespace stardag::tasks {

class TaskGraph {
 public:
  using Body = std::function<std::uint64_t()>;
  // Called once when the message has completed, from any thread (e.g. handed to
  // MessageThread::send / receive as their `done`).
  using Done = std::function<void()>;
  // Starts a message and returns at once, with the number of items (particles) it carries,
  // for the trace. It may call `done` itself (e.g. nothing to send).
  using Start = std::function<std::uint64_t(Done done)>;

  // Tasks record themselves in `profiler` while it records a step; nodes are named after
  // their kinds in `kinds`.
  explicit TaskGraph(Profiler& profiler, const KindTable& kinds = kind_table());
  ~TaskGraph();
  TaskGraph(const TaskGraph&) = delete;
  TaskGraph& operator=(const TaskGraph&) = delete;

  int add(TaskKind kind, int cell, Body body);
  // A hub: no work, it only joins many predecessors to many successors with n + m edges
  // instead of n x m.
  int add_hub(TaskKind kind);
  // A message node: `start` runs once all its predecessors have finished, its successors
  // once the message's `done` has been called. Message nodes start even after a task has
  // failed, so that every rank posts every message and no peer waits for ever.
  int add_message(TaskKind kind, int cell, Start start);
  // `after` starts only once `before` has finished (a message node: its message is done).
  void depend(int before, int after);

  // Runs every task once, in dependency order, and returns when all messages are done too.
  // The first exception a task (or a message's start) throws is rethrown here once the graph
  // is idle; the remaining task bodies are skipped, the message nodes still run.
  void run();

  std::size_t size() const { return record_.nodes.size(); }
  // Nodes (ids are node indices) and edges, as the profiler's writers read them.
  const GraphRecord& record() const { return record_; }

 private:
  struct MessageNode;
  void execute(int id);
  void start_message(MessageNode& node);
  void arrive(MessageNode& node);
  void note_failure(std::exception_ptr failure);

  Profiler& profiler_;
  const KindTable& kinds_;
  tbb::flow::graph graph_;
  tbb::flow::broadcast_node<tbb::flow::continue_msg> start_;
  std::deque<tbb::flow::continue_node<tbb::flow::continue_msg>> flow_nodes_;
  std::vector<std::unique_ptr<MessageNode>> message_nodes_;
  // Per node id, where edges end (waits for all predecessors) and where they begin: the same
  // continue_node for a task; a message node's joining node and its async_node.
  std::vector<tbb::flow::receiver<tbb::flow::continue_msg>*> inputs_;
  std::vector<tbb::flow::sender<tbb::flow::continue_msg>*> outputs_;
  GraphRecord record_;
  std::vector<Body> bodies_;
  std::vector<int> predecessors_;
  bool connected_ = false;
  std::uint64_t runs_ = 0;
  std::atomic<bool> failed_{false};
  std::mutex failure_mutex_;
  std::exception_ptr failure_;
};

}  // namespace stardag::tasks
