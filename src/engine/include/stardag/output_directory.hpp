#pragma once
// A run's output directory: created, locked while the run lives, and checked for the files
// of an earlier run, so that two runs never mix their snapshots in one directory.
#include <filesystem>
#include <string>
#include <vector>

namespace stardag {

// The files a run writes there (snapshots, statistics.csv, used_config.yaml, task traces,
// and the .partial files of an interrupted write), as names relative to the directory.
std::vector<std::string> previous_run_files(const std::filesystem::path& directory);

class OutputDirectory {
 public:
  // Collective. Rank 0 creates the directory, locks it (flock on `.stardag.lock`, held until
  // the destructor or the process ends) and looks for an earlier run's files: without
  // `overwrite` they are an error, with it they are removed. Every rank fails alike.
  OutputDirectory(std::filesystem::path directory, bool overwrite);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;
  const std::filesystem::path& path() const { return directory_; }

 private:
  std::string prepare(bool overwrite);  // rank 0: the error, or empty

  std::filesystem::path directory_;
  int lock_fd_ = -1;
};

}  // namespace stardag
