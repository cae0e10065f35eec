#include "stardag/tasks/trace_writer.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

namespace stardag::tasks {
namespace {

// Pastel fills (ColorBrewer Set3, then the light half of tab20) that keep black text legible.
constexpr std::string_view kPalette[] = {"#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3",
                                         "#fdb462", "#b3de69", "#fccde5", "#d9d9d9", "#bc80bd",
                                         "#ccebc5", "#ffed6f", "#aec7e8", "#ffbb78", "#98df8a",
                                         "#ff9896", "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d"};

std::size_t kind_index(TaskKind kind) { return static_cast<std::size_t>(kind); }

void append_int(std::string& out, long long value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

// Nanoseconds as microseconds with three decimals, exactly (no floating-point rounding).
void append_us(std::string& out, std::int64_t ns) {
  if (ns < 0) {
    out += '-';
    ns = -ns;
  }
  append_int(out, ns / 1000);
  const auto frac = static_cast<int>(ns % 1000);
  const char digits[4] = {'.', static_cast<char>('0' + frac / 100),
                          static_cast<char>('0' + frac / 10 % 10),
                          static_cast<char>('0' + frac % 10)};
  out.append(digits, 4);
}

void append_double(std::string& out, double value) {
  char buffer[32];
  const int n = std::snprintf(buffer, sizeof buffer, "%.9g", value);
  out.append(buffer, static_cast<std::size_t>(n));
}

// Appends `text` as the inside of a double-quoted JSON or DOT string. Control characters
// become spaces: Perfetto's JSON reader rejects them and reads no \u escapes.
void append_escaped(std::string& out, std::string_view text) {
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
  }
}

std::string escaped(std::string_view text) {
  std::string out;
  append_escaped(out, text);
  return out;
}

// Kind names escaped once, not per task.
std::vector<std::string> escaped_kind_names() {
  std::vector<std::string> names;
  for (const TaskKindInfo& info : task_kinds()) names.push_back(escaped(info.name));
  return names;
}

std::string format_duration(double seconds) {
  char buffer[32];
  if (seconds < 1e-3) {
    std::snprintf(buffer, sizeof buffer, "%.3g us", seconds * 1e6);
  } else if (seconds < 1.0) {
    std::snprintf(buffer, sizeof buffer, "%.3g ms", seconds * 1e3);
  } else {
    std::snprintf(buffer, sizeof buffer, "%.3g s", seconds);
  }
  return buffer;
}

double event_seconds(const TaskEvent& e) {
  return 1e-9 * static_cast<double>(e.end_ns - e.start_ns);
}

bool in_graph(const TaskEvent& e, std::size_t num_nodes) {
  return e.node >= 0 && static_cast<std::size_t>(e.node) < num_nodes;
}

// What the writers show of each node: its measured time, runs, and first start and thread.
struct NodeTotals {
  std::int64_t ns = 0;         // summed in integers, so files carry exact sums
  std::int64_t flight_ns = 0;  // messages: from start to completion
  double seconds() const { return 1e-9 * static_cast<double>(ns); }
  int runs = 0;
  std::int64_t start_ns = 0;
  std::int32_t thread = -1;
};

std::vector<NodeTotals> node_timings(const StepTrace& trace, std::size_t num_nodes) {
  std::vector<NodeTotals> timings(num_nodes);
  for (const TaskEvent& e : trace.events) {
    if (!in_graph(e, num_nodes)) continue;
    NodeTotals& t = timings[static_cast<std::size_t>(e.node)];
    if (t.runs == 0 || e.start_ns < t.start_ns) {
      t.start_ns = e.start_ns;
      t.thread = e.thread;
    }
    // A message's flight is no thread's work: its duration counts as zero.
    (is_message(e.kind) ? t.flight_ns : t.ns) += e.end_ns - e.start_ns;
    ++t.runs;
  }
  return timings;
}

// The part of the message flights during which some task ran, over their total time: the
// union of the task intervals, intersected with each flight.
double hidden_fraction(std::vector<std::pair<std::int64_t, std::int64_t>>& busy,
                       const std::vector<std::pair<std::int64_t, std::int64_t>>& flights) {
  std::sort(busy.begin(), busy.end());
  std::vector<std::pair<std::int64_t, std::int64_t>> merged;
  for (const auto& b : busy) {
    if (!merged.empty() && b.first <= merged.back().second)
      merged.back().second = std::max(merged.back().second, b.second);
    else
      merged.push_back(b);
  }
  double total = 0.0, hidden = 0.0;
  for (const auto& [start, end] : flights) {
    total += static_cast<double>(end - start);
    auto it = std::lower_bound(merged.begin(), merged.end(), std::make_pair(start, start),
                               [](const auto& a, const auto& b) { return a.second < b.first; });
    for (; it != merged.end() && it->first < end; ++it)
      hidden += static_cast<double>(std::min(end, it->second) - std::max(start, it->first));
  }
  return total > 0.0 ? hidden / total : 1.0;
}

}  // namespace

std::string_view kind_color(TaskKind kind) {
  return kPalette[kind_index(kind) % std::size(kPalette)];
}

std::vector<double> node_seconds(const StepTrace& trace, std::size_t num_nodes) {
  std::vector<double> seconds(num_nodes, 0.0);
  for (const TaskEvent& e : trace.events) {
    if (in_graph(e, num_nodes) && !is_message(e.kind))
      seconds[static_cast<std::size_t>(e.node)] += event_seconds(e);
  }
  return seconds;
}

StepSummary summarize(const StepTrace& trace, const GraphRecord& graph) {
  StepSummary s;
  s.step = trace.step;
  s.threads = trace.threads;
  s.rank = trace.rank;
  s.tasks = trace.events.size();
  s.tasks_per_kind.assign(task_kinds().size(), 0);
  s.work_per_kind.assign(task_kinds().size(), 0.0);
  double lone_task = 0.0;  // the longest task outside the graph
  std::vector<std::pair<std::int64_t, std::int64_t>> busy, flights;
  for (const TaskEvent& e : trace.events) {
    const double seconds = event_seconds(e);
    if (is_message(e.kind)) {
      s.message_seconds += seconds;
      flights.emplace_back(e.start_ns, e.end_ns);
      ++s.tasks_per_kind[kind_index(e.kind)];
      continue;
    }
    busy.emplace_back(e.start_ns, e.end_ns);
    s.work += seconds;
    const std::size_t k = kind_index(e.kind);
    if (k < s.tasks_per_kind.size()) {
      ++s.tasks_per_kind[k];
      s.work_per_kind[k] += seconds;
    }
    if (!in_graph(e, graph.nodes.size())) lone_task = std::max(lone_task, seconds);
  }
  s.span = std::max(critical_path(graph, node_seconds(trace, graph.nodes.size())), lone_task);
  s.hidden_fraction = hidden_fraction(busy, flights);
  s.wall = trace.wall_seconds;
  s.efficiency = s.threads > 0 && s.wall > 0.0 ? s.work / (s.threads * s.wall) : 0.0;
  s.speedup_bound = s.span > 0.0 ? s.work / s.span : 0.0;
  return s;
}

std::string trace_file_stem(long long step) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "step_%06lld", step);
  return buffer;
}

std::string summary_csv_header() {
  std::string out = "step,threads,rank,tasks";
  for (const TaskKindInfo& info : task_kinds()) out += ",tasks_" + std::string(info.name);
  out += ",work,span,wall,efficiency,speedup_bound";
  for (const TaskKindInfo& info : task_kinds()) out += ",work_" + std::string(info.name);
  out += ",message_seconds,hidden_fraction\n";
  return out;
}

std::string summary_csv_row(const StepSummary& s) {
  std::string out;
  append_int(out, s.step);
  out += ',';
  append_int(out, s.threads);
  out += ',';
  append_int(out, s.rank);
  out += ',';
  append_int(out, static_cast<long long>(s.tasks));
  for (std::size_t k = 0; k < task_kinds().size(); ++k) {
    out += ',';
    append_int(out, k < s.tasks_per_kind.size() ? static_cast<long long>(s.tasks_per_kind[k]) : 0);
  }
  for (const double value : {s.work, s.span, s.wall, s.efficiency, s.speedup_bound}) {
    out += ',';
    append_double(out, value);
  }
  for (std::size_t k = 0; k < task_kinds().size(); ++k) {
    out += ',';
    append_double(out, k < s.work_per_kind.size() ? s.work_per_kind[k] : 0.0);
  }
  for (const double value : {s.message_seconds, s.hidden_fraction}) {
    out += ',';
    append_double(out, value);
  }
  out += '\n';
  return out;
}

// Trace rows of a step's events: a task's thread; messages, which overlap one another, on
// rows of their own (kMessageRows + k), each message on the first row free when it starts.
constexpr std::int32_t kMessageRows = 1000;
std::vector<std::int32_t> event_rows(const StepTrace& trace) {
  std::vector<std::int32_t> rows(trace.events.size());
  std::vector<std::size_t> messages;
  for (std::size_t i = 0; i < trace.events.size(); ++i) {
    rows[i] = trace.events[i].thread;
    if (is_message(trace.events[i].kind)) messages.push_back(i);
  }
  std::sort(messages.begin(), messages.end(), [&](std::size_t a, std::size_t b) {
    return trace.events[a].start_ns < trace.events[b].start_ns;
  });
  std::vector<std::int64_t> row_free;  // when each message row's last message ended
  for (const std::size_t i : messages) {
    const TaskEvent& e = trace.events[i];
    std::size_t row = 0;
    while (row < row_free.size() && row_free[row] > e.start_ns) ++row;
    if (row == row_free.size()) row_free.push_back(0);
    row_free[row] = e.end_ns;
    rows[i] = kMessageRows + static_cast<std::int32_t>(row);
  }
  return rows;
}

std::string chrome_trace_json(std::span<const StepTrace> ranks) {
  const std::vector<std::string> kind_names = escaped_kind_names();
  std::size_t events = 0;
  for (const StepTrace& trace : ranks) events += trace.events.size();
  std::string out;
  out.reserve(4096 + 180 * events);
  // Perfetto reads displayTimeUnit only at the start, and stops at a top-level key it does
  // not know: so this key first, then traceEvents, then otherData.
  out += "{\"displayTimeUnit\":\"ns\",\"traceEvents\":[\n";
  bool first = true;
  auto separate = [&] {
    if (!first) out += ",\n";
    first = false;
  };

  // Metadata: a process per rank, a thread row per thread that ran a task, in order.
  for (const StepTrace& trace : ranks) {
    separate();
    out += nlohmann::json{{"name", "process_name"},
                          {"ph", "M"},
                          {"pid", trace.rank},
                          {"args", {{"name", "rank " + std::to_string(trace.rank)}}}}
               .dump();
    separate();
    out += nlohmann::json{{"name", "process_sort_index"},
                          {"ph", "M"},
                          {"pid", trace.rank},
                          {"args", {{"sort_index", trace.rank}}}}
               .dump();
    const std::vector<std::int32_t> rows = event_rows(trace);
    const std::set<std::int32_t> threads(rows.begin(), rows.end());
    for (const std::int32_t thread : threads) {
      separate();
      const std::string name = thread >= kMessageRows
                                   ? "messages " + std::to_string(thread - kMessageRows)
                                   : "thread " + std::to_string(thread);
      out += nlohmann::json{{"name", "thread_name"},
                            {"ph", "M"},
                            {"pid", trace.rank},
                            {"tid", thread},
                            {"args", {{"name", name}}}}
                 .dump();
      separate();
      out += nlohmann::json{{"name", "thread_sort_index"},
                            {"ph", "M"},
                            {"pid", trace.rank},
                            {"tid", thread},
                            {"args", {{"sort_index", thread}}}}
                 .dump();
    }
  }

  // The tasks, written by hand: a step may have 10^5 of them, too many for a DOM.
  for (const StepTrace& trace : ranks) {
    const std::vector<std::int32_t> rows = event_rows(trace);
    for (std::size_t i = 0; i < trace.events.size(); ++i) {
      const TaskEvent& e = trace.events[i];
      const std::size_t k = kind_index(e.kind);
      const std::string& kind = k < kind_names.size() ? kind_names[k] : kind_names.front();
      separate();
      out += "{\"name\":\"";
      out += kind;
      if (e.cell >= 0) {
        out += ' ';
        append_int(out, e.cell);
      }
      out += "\",\"cat\":\"";
      out += kind;
      out += "\",\"ph\":\"X\",\"ts\":";
      append_us(out, e.start_ns - trace.start_ns);
      out += ",\"dur\":";
      append_us(out, e.end_ns - e.start_ns);
      out += ",\"pid\":";
      append_int(out, trace.rank);
      out += ",\"tid\":";
      append_int(out, rows[i]);
      out += ",\"args\":{\"cell\":";
      append_int(out, e.cell);
      out += ",\"particles\":";
      append_int(out, static_cast<long long>(e.particles));
      out += ",\"node\":";
      append_int(out, e.node);
      out += "}}";
    }
  }
  out += "\n],\n";

  // otherData holds strings only (the format's own definition).
  nlohmann::json other = nlohmann::json::object();
  other["generator"] = "stardag";
  if (!ranks.empty()) {
    other["step"] = std::to_string(ranks.front().step);
    other["threads"] = std::to_string(ranks.front().threads);
  }
  other["ranks"] = std::to_string(ranks.size());
  std::string walls, kinds;
  for (const StepTrace& trace : ranks) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%s%.9g", walls.empty() ? "" : ",", trace.wall_seconds);
    walls += buffer;
  }
  other["wall_seconds"] = walls;  // per rank, in rank order of this file
  for (const TaskKindInfo& info : task_kinds()) {
    if (!kinds.empty()) kinds += ',';
    kinds += info.name;
    other["color." + std::string(info.name)] = std::string(kind_color(info.kind));
  }
  other["kinds"] = kinds;
  out += "\"otherData\":";
  out += other.dump();
  out += "}\n";
  return out;
}

std::string chrome_trace_json(const StepTrace& trace) {
  return chrome_trace_json(std::span<const StepTrace>(&trace, 1));
}

std::string graph_dot(const GraphRecord& graph, const StepTrace* trace) {
  const std::vector<NodeTotals> timings =
      trace ? node_timings(*trace, graph.nodes.size()) : std::vector<NodeTotals>{};
  std::string out;
  out.reserve(4096 + 200 * graph.nodes.size() + 24 * graph.edges.size());
  out += "digraph tasks {\n";
  if (trace) {
    const StepSummary s = summarize(*trace, graph);
    out += "  label=\"step " + std::to_string(s.step) + ", rank " + std::to_string(s.rank) + ": " +
           std::to_string(s.tasks) + " tasks on " + std::to_string(s.threads) + " threads; work " +
           format_duration(s.work) + ", span " + format_duration(s.span) + ", wall " +
           format_duration(s.wall) + "\";\n  labelloc=t;\n";
  }
  out += "  node [shape=box, style=\"rounded,filled\", fontname=\"Helvetica\", fontsize=10];\n";
  out += "  edge [arrowsize=0.6];\n";

  const std::vector<std::string> kind_names = escaped_kind_names();
  std::vector<bool> kind_used(kind_names.size(), false);
  for (std::size_t i = 0; i < graph.nodes.size(); ++i) {
    const NodeInfo& node = graph.nodes[i];
    const std::size_t k = kind_index(node.kind);
    kind_used.at(k) = true;
    out += "  n";
    append_int(out, static_cast<long long>(i));
    out += " [label=\"";
    out += kind_names[k];
    if (node.cell >= 0) {
      out += node.other_cell >= 0 ? "\\ncells " : "\\ncell ";
      append_int(out, node.cell);
      if (node.other_cell >= 0) {
        out += '-';
        append_int(out, node.other_cell);
      }
    }
    if (trace && timings[i].runs > 0) {
      out += "\\n";
      out += format_duration(timings[i].seconds());
    }
    out += "\", fillcolor=\"";
    out += kind_color(node.kind);
    out += "\", tooltip=\"";
    append_escaped(out, node.name);
    out += "\", kind=\"";
    out += kind_names[k];
    out += '"';
    if (trace) {
      // For scripts/replay_trace.py; Graphviz keeps attributes it does not know.
      out += ", duration_us=\"";
      append_us(out, timings[i].ns);
      out += '"';
    }
    out += "];\n";
  }
  for (const auto& [from, to] : graph.edges) {
    out += "  n";
    append_int(out, from);
    out += " -> n";
    append_int(out, to);
    out += ";\n";
  }

  // A legend of the kinds present, apart from the tasks.
  out += "  subgraph cluster_legend {\n    label=\"task kinds\";\n    fontsize=10;\n";
  for (const TaskKindInfo& info : task_kinds()) {
    if (!kind_used[kind_index(info.kind)]) continue;
    out += "    legend_" + std::string(info.name) + " [label=\"" + escaped(info.name) +
           "\", fillcolor=\"" + std::string(kind_color(info.kind)) + "\"];\n";
  }
  out += "  }\n}\n";
  return out;
}

std::string graph_json(const GraphRecord& graph, const StepTrace& trace) {
  const std::vector<NodeTotals> timings = node_timings(trace, graph.nodes.size());
  const StepSummary s = summarize(trace, graph);
  nlohmann::json head = {{"format", "stardag.task_graph"},
                         {"version", 1},
                         {"step", s.step},
                         {"rank", s.rank},
                         {"threads", s.threads},
                         {"tasks", s.tasks},
                         {"work_seconds", s.work},
                         {"span_seconds", s.span},
                         {"wall_seconds", s.wall}};
  nlohmann::json kinds = nlohmann::json::array();
  for (const TaskKindInfo& info : task_kinds()) {
    kinds.push_back(
        {{"name", std::string(info.name)}, {"color", std::string(kind_color(info.kind))}});
  }
  head["kinds"] = std::move(kinds);
  std::string out = head.dump();
  out.pop_back();  // reopen the object for the two big arrays, written by hand

  out.reserve(out.size() + 200 * graph.nodes.size() + 24 * graph.edges.size());
  const std::vector<std::string> kind_names = escaped_kind_names();
  out += ",\"nodes\":[\n";
  for (std::size_t i = 0; i < graph.nodes.size(); ++i) {
    const NodeInfo& node = graph.nodes[i];
    const NodeTotals& t = timings[i];
    if (i > 0) out += ",\n";
    out += "{\"id\":";
    append_int(out, static_cast<long long>(i));
    out += ",\"kind\":\"";
    out += kind_names.at(kind_index(node.kind));
    out += "\",\"cell\":";
    append_int(out, node.cell);
    out += ",\"other_cell\":";
    append_int(out, node.other_cell);
    out += ",\"name\":\"";
    append_escaped(out, node.name);
    out += "\",\"runs\":";
    append_int(out, t.runs);
    out += ",\"duration_us\":";
    append_us(out, t.ns);
    out += ",\"flight_us\":";
    append_us(out, t.flight_ns);
    out += ",\"start_us\":";
    append_us(out, t.runs > 0 ? t.start_ns - trace.start_ns : 0);
    out += ",\"thread\":";
    append_int(out, t.thread);
    out += '}';
  }
  out += "\n],\"edges\":[\n";
  for (std::size_t i = 0; i < graph.edges.size(); ++i) {
    if (i > 0) out += ",\n";
    out += '[';
    append_int(out, graph.edges[i].first);
    out += ',';
    append_int(out, graph.edges[i].second);
    out += ']';
  }
  out += "\n]}\n";
  return out;
}

}  // namespace stardag::tasks
