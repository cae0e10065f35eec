#pragma once
// What a traced step leaves behind, as text for the engine to write (through
// io::write_text_file) under output/tasks/:
//   step_NNNNNN.trace.json  chrome_trace_json   Chrome Trace Event format, opens in Perfetto
//   step_NNNNNN.dot         graph_dot           the dependency graph, for Graphviz
//   step_NNNNNN.graph.json  graph_json          nodes, edges and measured times, for
//                                               scripts/replay_trace.py
//   summary.csv             summary_csv_header  once, then summary_csv_row per traced step
// tasks/ writes no files itself, so it stays free of the io layer.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "stardag/tasks/graph_record.hpp"
#include "stardag/tasks/profiler.hpp"
#include "stardag/tasks/task_kinds.hpp"

namespace stardag::tasks {

// One row of summary.csv.
struct StepSummary {
  long long step = 0;
  int threads = 0;
  int rank = 0;
  std::size_t tasks = 0;                    // executed tasks (events)
  std::vector<std::size_t> tasks_per_kind;  // indexed by TaskKind
  std::vector<double> work_per_kind;        // seconds, indexed by TaskKind
  double work = 0.0;                        // sum of task times, seconds
  double span = 0.0;           // critical path through the graph weighted by task times
  double wall = 0.0;           // the step's wall time, seconds
  double efficiency = 0.0;     // work / (threads * wall)
  double speedup_bound = 0.0;  // work / span: no number of threads can beat it
  // Messages (sends and receives, not counted in work or span): their summed flight time,
  // and the fraction of it during which some thread of the rank was computing.
  double message_seconds = 0.0;
  double hidden_fraction = 1.0;
};

// Measured seconds per graph node (summed if a node ran more than once; 0 if it did not run;
// 0 for messages, which occupy no thread).
// Events of no node (node < 0 or >= num_nodes) are left out.
std::vector<double> node_seconds(const StepTrace& trace, std::size_t num_nodes);

// The summary of a traced step run over `graph`. Events of no graph node count in the work and
// each stands alone in the span. Throws std::invalid_argument on a malformed graph.
StepSummary summarize(const StepTrace& trace, const GraphRecord& graph);

// "step_000042": the stem of a traced step's files.
std::string trace_file_stem(long long step);

// Columns: step,threads,rank,tasks,tasks_<kind>...,work,span,wall,efficiency,speedup_bound,
// work_<kind>... (a column per kind of the kind table; times in seconds). Ends with '\n'.
std::string summary_csv_header();
std::string summary_csv_row(const StepSummary& summary);

// One "X" event per task (name "kind cell", cat = kind, ts and dur in microseconds from the
// step's start, pid = rank, tid = thread, args {cell, particles, node}), with metadata events
// naming ranks and threads. Several ranks' traces of one step go in one file.
std::string chrome_trace_json(std::span<const StepTrace> ranks);
std::string chrome_trace_json(const StepTrace& trace);

// The dependency graph in Graphviz DOT: nodes labelled by kind and cell(s), filled with their
// kind's colour, with their measured time when `trace` is given; a legend of the kinds.
std::string graph_dot(const GraphRecord& graph, const StepTrace* trace = nullptr);

// Nodes (kind, cell, measured duration, thread, start) and edges of a traced step, for replay.
std::string graph_json(const GraphRecord& graph, const StepTrace& trace);

// The colour ("#rrggbb") a kind has in every plot and graph.
std::string_view kind_color(TaskKind kind);

}  // namespace stardag::tasks
