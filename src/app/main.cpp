// build/bin/stardag: MPI around the command line.
//
// A bad input is usually seen by every rank alike (the same config, the same IC header); then
// rank 0 alone prints the error line and all ranks exit cleanly. An error seen by some ranks
// only must still end the others, which may be waiting in a collective: the failing ranks
// agree through a non-blocking barrier on a communicator of their own, and when the others do
// not join it within a grace period, the job is aborted.
#include <mpi.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>

#include "stardag/cli.hpp"
#include "stardag/modules/registry.hpp"

namespace {

// True when every rank reached the barrier (all failed) within the grace period.
bool all_ranks_failed(MPI_Comm failures) {
  MPI_Request request;
  MPI_Ibarrier(failures, &request);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  int done = 0;
  while (!done && std::chrono::steady_clock::now() < deadline) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (!done) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done != 0;
}

}  // namespace

int main(int argc, char** argv) {
  // A write past the file size limit (ulimit -f) then fails with EFBIG and is reported like a
  // full disk, instead of the signal killing the process without a word.
  std::signal(SIGXFSZ, SIG_IGN);
  stardag::install_modules();  // the modules' configuration keys and task kinds
  int provided = 0;
  // The halo messages travel on a thread of their own (tasks::MessageThread).
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  int ranks = 1, rank = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm failures;
  MPI_Comm_dup(MPI_COMM_WORLD, &failures);

  int code = 1;
  std::string message;
  try {
    code = stardag::command_line(argc, argv, message);
  } catch (const std::exception& e) {
    message = std::string("stardag: error: internal: ") + e.what();
    code = 70;
  }
  if (code != 0 && ranks > 1) {
    if (!all_ranks_failed(failures)) {
      std::fprintf(stderr, "%s (rank %d)\n", message.c_str(), rank);
      std::fflush(stderr);
      MPI_Abort(MPI_COMM_WORLD, code);
    }
    if (rank == 0 && !message.empty()) std::fprintf(stderr, "%s\n", message.c_str());
  } else if (!message.empty()) {
    std::fprintf(stderr, "%s\n", message.c_str());
  }
  MPI_Comm_free(&failures);
  MPI_Finalize();
  return code;
}
