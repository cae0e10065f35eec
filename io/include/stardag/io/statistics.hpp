#pragma once
// output/statistics.csv: a header line, then one row per step.
#include <array>
#include <cstdio>
#include <string>
#include <vector>

namespace stardag::io {

struct StepStatistics {
  long long step = 0;
  double time = 0.0;
  double dt = 0.0;
  double e_kin = 0.0;
  double e_therm = 0.0;
  double e_pot = 0.0;
  std::array<double, 3> momentum{0.0, 0.0, 0.0};
  double mass = 0.0;
  long long active = 0;
  double wall_seconds = 0.0;
  std::vector<double> extra{};  // the modules' columns, in the order the writer was given
  double e_tot() const { return e_kin + e_therm + e_pot; }
};

class StatisticsWriter {
 public:
  // `extra_columns`: the modules' columns, after the engine's (none: the file is as it was
  // before modules had columns).
  explicit StatisticsWriter(const std::string& path,
                            const std::vector<std::string>& extra_columns = {});
  ~StatisticsWriter();
  StatisticsWriter(const StatisticsWriter&) = delete;
  StatisticsWriter& operator=(const StatisticsWriter&) = delete;
  void write(const StepStatistics& row);

 private:
  std::FILE* file_ = nullptr;
  std::string path_, partial_;
  long long rows_ = 0;
  std::size_t extra_ = 0;
};

}  // namespace stardag::io
