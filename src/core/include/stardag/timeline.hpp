#pragma once
// The integer timeline of individual power-of-two time steps (as Gadget-2): the run
// [begin, end] is 2^kTimelineBits ticks; a particle in bin b takes steps of 2^b ticks, and
// it is active when its step ends at the current tick.
#include <cstdint>

namespace stardag {

inline constexpr int kTimelineBits = 56;
inline constexpr std::int64_t kTimelineTicks = std::int64_t{1} << kTimelineBits;
using Tick = std::int64_t;

class Timeline {
 public:
  Timeline(double begin, double end)
      : begin_(begin), end_(end), tick_((end - begin) / kTimelineTicks) {}

  double time(Tick t) const {
    return t == kTimelineTicks ? end_ : begin_ + static_cast<double>(t) * tick_;
  }
  // The tick nearest to time t (clamped to the run).
  Tick tick_of(double t) const;
  double tick_length() const { return tick_; }

  static Tick step_ticks(int bin) { return Tick{1} << bin; }
  // Largest bin whose step does not exceed dt (dt > 0); -1 when dt is below one tick.
  int bin_for(double dt) const;
  // Largest bin a particle may move to at tick `now`: a longer step must start on a multiple
  // of its length, so that all particles of a bin stay synchronised.
  static int largest_bin_at(Tick now);

 private:
  double begin_, end_, tick_;
};

}  // namespace stardag
