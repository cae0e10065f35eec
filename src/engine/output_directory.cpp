#include "stardag/output_directory.hpp"

#include <fcntl.h>
#include <mpi.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <regex>

#include "stardag/error.hpp"

namespace stardag {

namespace fs = std::filesystem;

namespace {

const char* const kLockName = ".stardag.lock";

bool written_by_a_run(const std::string& name) {
  static const std::regex pattern(
      R"(snapshot_\d{4,}\.hdf5|statistics\.csv|used_config\.yaml|\..*\.partial)");
  return std::regex_match(name, pattern);
}

bool written_by_traces(const std::string& name) {
  static const std::regex pattern(
      R"(step_\d{6,}\.(trace\.json|dot|graph\.json)|summary\.csv|\..*\.partial)");
  return std::regex_match(name, pattern);
}

std::string host_name() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "?";
  return name;
}

// Who holds the lock, as its holder wrote it: "pid N on HOST".
std::string lock_holder(int fd) {
  char text[300] = {};
  const ssize_t n = pread(fd, text, sizeof(text) - 1, 0);
  if (n <= 0) return "another process";
  std::string holder(text, static_cast<std::size_t>(n));
  holder.erase(std::remove(holder.begin(), holder.end(), '\n'), holder.end());
  return holder;
}

std::string listing(const std::vector<std::string>& names) {
  std::string text;
  const std::size_t shown = std::min<std::size_t>(names.size(), 3);
  for (std::size_t i = 0; i < shown; ++i) text += (i ? ", " : "") + names[i];
  if (names.size() > shown) text += fmt::format(" and {} more", names.size() - shown);
  return text;
}

}  // namespace

std::vector<std::string> previous_run_files(const fs::path& directory) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(directory, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && written_by_a_run(name)) names.push_back(name);
  }
  for (const auto& entry : fs::directory_iterator(directory / "tasks", ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && written_by_traces(name)) names.push_back("tasks/" + name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

OutputDirectory::OutputDirectory(fs::path directory, bool overwrite)
    : directory_(std::move(directory)) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  std::string error = rank == 0 ? prepare(overwrite) : std::string();
  int size = static_cast<int>(error.size());
  MPI_Bcast(&size, 1, MPI_INT, 0, MPI_COMM_WORLD);
  error.resize(static_cast<std::size_t>(size));
  MPI_Bcast(error.data(), size, MPI_CHAR, 0, MPI_COMM_WORLD);
  if (!error.empty()) throw Error(error);
}

OutputDirectory::~OutputDirectory() {
  if (lock_fd_ >= 0) close(lock_fd_);  // releases the flock
}

std::string OutputDirectory::prepare(bool overwrite) {
  const std::string dir = directory_.string();
  std::error_code ec;
  fs::create_directories(directory_, ec);
  if (ec) return fmt::format("output.directory: cannot create {}: {}", dir, ec.message());
  const fs::path lock_path = directory_ / kLockName;
  lock_fd_ = open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0)
    return fmt::format("output.directory: cannot create {}: {}", lock_path.string(),
                       std::strerror(errno));
  if (flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    const std::string holder = lock_holder(lock_fd_);
    close(lock_fd_);
    lock_fd_ = -1;
    return fmt::format(
        "output.directory {} is in use by another run ({}): give each run a directory of its "
        "own",
        dir, holder);
  }
  const std::string holder = fmt::format("pid {} on {}\n", getpid(), host_name());
  if (ftruncate(lock_fd_, 0) != 0 || pwrite(lock_fd_, holder.data(), holder.size(), 0) < 0)
    return fmt::format("output.directory: cannot write {}: {}", lock_path.string(),
                       std::strerror(errno));

  const std::vector<std::string> previous = previous_run_files(directory_);
  // What an earlier run produced: its snapshots, statistics and traces. A run that failed
  // before its first row left only its used_config.yaml (and perhaps a .partial file), which
  // are replaced without asking, so that running again after fixing the config just works.
  std::vector<std::string> results;
  for (const std::string& name : previous)
    if (name != "used_config.yaml" && !name.ends_with(".partial")) results.push_back(name);
  if (!results.empty() && !overwrite)
    return fmt::format(
        "output.directory {} holds the files of an earlier run ({}): give another directory, "
        "remove them, or run with --overwrite (output.overwrite: true) to replace them",
        dir, listing(results));
  for (const std::string& name : previous) {
    fs::remove(directory_ / name, ec);
    if (ec)
      return fmt::format("output.directory: cannot remove the earlier run's {}: {}",
                         (directory_ / name).string(), ec.message());
  }
  return {};
}

}  // namespace stardag
