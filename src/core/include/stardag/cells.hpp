#pragma once
// The oct-tree of cells over Peano-Hilbert-sorted particles. Each cell is a key range and,
// per species, a contiguous index range. Cells split until they hold at most
// `max_particles`; those leaves are the top-level cells, the units of work of the step graph.
#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "stardag/particles.hpp"
#include "stardag/peano_hilbert.hpp"

namespace stardag {

struct Cell {
  std::uint64_t key_begin = 0;  // keys in [key_begin, key_end)
  std::uint64_t key_end = 0;
  int depth = 0;
  std::array<double, 3> lower{};  // geometric cube: lower corner and side
  double side = 0.0;
  std::array<std::size_t, kNumSpecies> begin{};  // per species: particles [begin, end)
  std::array<std::size_t, kNumSpecies> end{};
  int parent = -1;
  int first_child = -1;  // children are contiguous: [first_child, first_child + children)
  int children = 0;

  std::size_t count(Species s) const {
    return end[static_cast<int>(s)] - begin[static_cast<int>(s)];
  }
  std::size_t count() const;
  bool is_leaf() const { return children == 0; }
};

struct CellTree {
  std::vector<Cell> cells;     // cells[0] is the root
  std::vector<int> top_level;  // leaves, in Peano-Hilbert order
};

// Keys of one species' particles in the frame.
std::vector<std::uint64_t> particle_keys(const ParticleStore& store, const IntegerFrame& frame);

// Sets every particle's Field::order_key to the key of its position.
void assign_order_keys(Particles& particles, const IntegerFrame& frame);
// Sorts every store by Field::order_key (ties by particle ID, so the order never depends on
// threads or ranks) and returns the sorted keys per species.
std::array<std::vector<std::uint64_t>, kNumSpecies> sort_by_order_key(Particles& particles);
// Both: sorted by the keys of the present positions.
std::array<std::vector<std::uint64_t>, kNumSpecies> sort_by_key(Particles& particles,
                                                                const IntegerFrame& frame);

// Says whether a cell whose particles' keys span [first, last] must split whatever its count
// (a distributed run: no top-level cell may hold particles of two ranks' domains).
using MustSplit = std::function<bool(std::uint64_t first, std::uint64_t last)>;

// The tree of the sorted particles (keys as sort_by_order_key returns them; the cells' cubes
// are those of the keys, wherever the particles have moved since the keys were made).
CellTree build_cell_tree(const Particles& particles,
                         const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                         const IntegerFrame& frame, std::size_t max_particles,
                         const MustSplit& must_split = nullptr);

}  // namespace stardag
