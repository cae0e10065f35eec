#include "stardag/trace_output.hpp"

#include <mpi.h>

#include <vector>

#include "stardag/io/atomic_file.hpp"
#include "stardag/tasks/trace_writer.hpp"

namespace stardag {

TaskTraceOutput::TaskTraceOutput(std::filesystem::path directory, long long every)
    : directory_(std::move(directory)), every_(every), summary_(tasks::summary_csv_header()) {}

void TaskTraceOutput::write(const Simulation& simulation, long long step) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // Each rank's summary row is made against its own graph; the trace goes to rank 0 as bytes.
  const tasks::StepTrace& trace = simulation.last_trace();
  const std::string row =
      tasks::summary_csv_row(tasks::summarize(trace, simulation.graph().record()));
  const std::vector<char> packed = tasks::pack_step_trace(trace);

  auto gather = [&](const std::vector<char>& mine, std::vector<int>& sizes) {
    int size = static_cast<int>(mine.size());
    sizes.assign(ranks, 0);
    MPI_Gather(&size, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::vector<int> offsets(ranks, 0);
    for (int r = 1; r < ranks; ++r) offsets[r] = offsets[r - 1] + sizes[r - 1];
    std::vector<char> all(rank == 0 ? offsets.back() + sizes.back() : 0);
    MPI_Gatherv(mine.data(), size, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, 0,
                MPI_COMM_WORLD);
    return all;
  };
  std::vector<int> trace_sizes, row_sizes;
  const std::vector<char> traces = gather(packed, trace_sizes);
  const std::vector<char> rows = gather(std::vector<char>(row.begin(), row.end()), row_sizes);
  if (rank != 0) return;

  std::vector<tasks::StepTrace> per_rank;
  std::size_t offset = 0;
  for (int r = 0; r < ranks; ++r) {
    per_rank.push_back(
        tasks::unpack_step_trace(std::span<const char>(traces.data() + offset, trace_sizes[r])));
    offset += trace_sizes[r];
  }
  summary_.append(rows.begin(), rows.end());
  const std::string stem = tasks::trace_file_stem(step);
  io::write_text_file(directory_ / (stem + ".trace.json"), tasks::chrome_trace_json(per_rank));
  io::write_text_file(directory_ / (stem + ".dot"),
                      tasks::graph_dot(simulation.graph().record(), &per_rank[0]));
  io::write_text_file(directory_ / (stem + ".graph.json"),
                      tasks::graph_json(simulation.graph().record(), per_rank[0]));
  io::write_text_file(directory_ / "summary.csv", summary_);
}

}  // namespace stardag
