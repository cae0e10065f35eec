#include "stardag/io/statistics.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "stardag/error.hpp"
#include "stardag/io/atomic_file.hpp"

namespace stardag::io {

// Rows go to the hidden partial file and are flushed as they come, so a running (or crashed)
// job's progress can be read there; the file takes its final name when the writer closes.
StatisticsWriter::StatisticsWriter(const std::string& path,
                                   const std::vector<std::string>& extra_columns)
    : path_(path), partial_(partial_path(path).string()), extra_(extra_columns.size()) {
  file_ = std::fopen(partial_.c_str(), "w");
  if (!file_) fail("cannot write {}: {}", partial_, std::strerror(errno));
  std::string header =
      "step,time,dt,e_kin,e_therm,e_pot,e_tot,mom_x,mom_y,mom_z,mass,active,wall_seconds";
  for (const std::string& column : extra_columns) header += "," + column;
  std::fprintf(file_, "%s\n", header.c_str());
  std::fflush(file_);
}

// Also when the run ends by an error or a signal: the rows written are true and complete.
// A run that wrote no row leaves nothing, and an earlier statistics.csv stays as it was.
StatisticsWriter::~StatisticsWriter() {
  if (!file_) return;
  const bool written = std::fclose(file_) == 0 && rows_ > 0;
  std::error_code ec;
  if (written)
    std::filesystem::rename(partial_, path_, ec);
  else
    std::filesystem::remove(partial_, ec);
}

void StatisticsWriter::write(const StepStatistics& r) {
  std::fprintf(file_, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%lld,%.6g",
               r.step, r.time, r.dt, r.e_kin, r.e_therm, r.e_pot, r.e_tot(), r.momentum[0],
               r.momentum[1], r.momentum[2], r.mass, r.active, r.wall_seconds);
  if (r.extra.size() != extra_)
    fail("internal: a statistics row with {} module columns for {}", r.extra.size(), extra_);
  for (const double value : r.extra) std::fprintf(file_, ",%.17g", value);
  std::fputc('\n', file_);
  if (std::fflush(file_) != 0) fail("cannot write {}: {}", partial_, std::strerror(errno));
  ++rows_;
}

}  // namespace stardag::io
