#include "stardag/timeline.hpp"

#include <bit>
#include <cmath>

namespace stardag {

Tick Timeline::tick_of(double t) const {
  if (t <= begin_) return 0;
  if (t >= end_) return kTimelineTicks;
  return static_cast<Tick>(std::llround((t - begin_) / tick_));
}

int Timeline::bin_for(double dt) const {
  if (!(dt >= tick_)) return -1;
  const double steps = dt / tick_;
  if (steps >= static_cast<double>(kTimelineTicks)) return kTimelineBits;
  const auto whole = static_cast<std::uint64_t>(steps);
  return std::bit_width(whole) - 1;  // floor(log2)
}

int Timeline::largest_bin_at(Tick now) {
  if (now == 0) return kTimelineBits;
  return std::countr_zero(static_cast<std::uint64_t>(now));
}

}  // namespace stardag
