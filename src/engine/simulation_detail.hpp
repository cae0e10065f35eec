#pragma once
// Helpers the files of Simulation share (not part of its interface).
#include <algorithm>
#include <cstdint>

#include "stardag/cells.hpp"
#include "stardag/integrator.hpp"
#include "stardag/particles.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

template <typename Fn>
inline void for_each_in_cell(const Cell& cell, Particles& particles, Fn&& fn) {
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) fn(particles[s], i);
  }
}

// The first tick at which a step of the cell's particles ends.
inline Tick next_step_end(const Cell& cell, Particles& particles) {
  Tick next = kTimelineTicks;
  for_each_in_cell(cell, particles, [&](const ParticleStore& store, std::size_t i) {
    next = std::min(next, Integrator::step_end(store, i));
  });
  return next;
}

}  // namespace stardag
