#pragma once
// output.task_trace: per traced step, output/tasks/step_NNNNNN.trace.json (Chrome Trace Event
// format, every rank's tasks, pid = rank), step_NNNNNN.dot and .graph.json (the graph with
// measured times, for scripts/replay_trace.py), and a row per rank in tasks/summary.csv.
#include <filesystem>
#include <string>

#include "stardag/simulation.hpp"

namespace stardag {

class TaskTraceOutput {
 public:
  // every: 0 = off, N = every N-th step (step 0, N, 2N, ...).
  TaskTraceOutput(std::filesystem::path directory, long long every);
  bool due(long long step) const { return every_ > 0 && step % every_ == 0; }
  // Collective: every rank's trace of the step just taken goes to rank 0, which writes.
  void write(const Simulation& simulation, long long step);

 private:
  std::filesystem::path directory_;
  long long every_;
  std::string summary_;  // summary.csv so far, rewritten whole at each traced step
};

}  // namespace stardag
