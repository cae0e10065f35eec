#pragma once
// SIGTERM, SIGINT and SIGUSR1 ask a run to stop cleanly: the step under way and its writes
// finish, then the run ends with one line saying what it kept. (Batch systems send SIGTERM
// before the kill; a second SIGINT kills at once, as a user pressing Ctrl-C twice expects.)
#include <stdexcept>
#include <string>

namespace stardag {

class StopSignals {
 public:
  StopSignals();   // installs the handlers
  ~StopSignals();  // restores the previous ones
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  // The signal received on this rank (0 if none).
  static int received();
  // The signal received on any rank (0 if none); collective, so every rank stops at the
  // same step.
  static int received_on_any_rank();
};

std::string signal_name(int signal);

// Thrown when a run stops on a signal: the command line prints what() and exits with
// 128 + signal, the shell's convention for a process ended by that signal.
class Stopped : public std::runtime_error {
 public:
  Stopped(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

}  // namespace stardag
