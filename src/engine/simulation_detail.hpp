#pragma once
// Helpers the files of Simulation share (not part of its interface).
#include <cstdint>

#include "stardag/cells.hpp"
#include "stardag/particles.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

inline Tick step_length(std::int64_t bin) {
  return bin < 0 ? 0 : Timeline::step_ticks(static_cast<int>(bin));
}

template <typename Fn>
inline void for_each_in_cell(const Cell& cell, Particles& particles, Fn&& fn) {
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) fn(particles[s], i);
  }
}

}  // namespace stardag
