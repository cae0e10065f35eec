#include "stardag/cells.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <numeric>

namespace stardag {

std::size_t Cell::count() const {
  std::size_t n = 0;
  for (int s = 0; s < kNumSpecies; ++s) n += end[s] - begin[s];
  return n;
}

std::vector<std::uint64_t> particle_keys(const ParticleStore& store, const IntegerFrame& frame) {
  std::vector<std::uint64_t> keys(store.size());
  const auto pos = store.real(Field::coordinates);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keys.size(), 4096), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const auto g = frame.to_grid(&pos[3 * i]);
      keys[i] = peano_hilbert_key(g[0], g[1], g[2]);
    }
  });
  return keys;
}

void assign_order_keys(Particles& particles, const IntegerFrame& frame) {
  for (ParticleStore& store : particles.stores) {
    const std::vector<std::uint64_t> keys = particle_keys(store, frame);
    auto column = store.integer(Field::order_key);
    for (std::size_t i = 0; i < keys.size(); ++i) column[i] = static_cast<std::int64_t>(keys[i]);
  }
}

std::array<std::vector<std::uint64_t>, kNumSpecies> sort_by_order_key(Particles& particles) {
  std::array<std::vector<std::uint64_t>, kNumSpecies> sorted_keys;
  for (Species s : kAllSpecies) {
    ParticleStore& store = particles[s];
    const auto keys = store.integer(Field::order_key);
    struct Entry {
      std::uint64_t key, id;
      std::size_t index;
    };
    std::vector<Entry> entries(store.size());
    const auto ids = store.ids();
    for (std::size_t i = 0; i < entries.size(); ++i)
      entries[i] = {static_cast<std::uint64_t>(keys[i]), ids[i], i};
    // (key, id) is unique, so any correct sort gives the same order.
    tbb::parallel_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
      return a.key != b.key ? a.key < b.key : a.id < b.id;
    });
    std::vector<std::size_t> order(entries.size());
    auto& out = sorted_keys[static_cast<int>(s)];
    out.resize(entries.size());
    for (std::size_t j = 0; j < entries.size(); ++j) {
      order[j] = entries[j].index;
      out[j] = entries[j].key;
    }
    store.permute(order);
  }
  return sorted_keys;
}

std::array<std::vector<std::uint64_t>, kNumSpecies> sort_by_key(Particles& particles,
                                                                const IntegerFrame& frame) {
  assign_order_keys(particles, frame);
  return sort_by_order_key(particles);
}

namespace {

struct Builder {
  const Particles& particles;
  const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys;
  const IntegerFrame& frame;
  std::size_t max_particles;
  const MustSplit& must_split;
  CellTree tree;

  // Index range of keys in [lo, hi) within [from, to) of one species.
  std::pair<std::size_t, std::size_t> range(int s, std::uint64_t lo, std::uint64_t hi,
                                            std::size_t from, std::size_t to) const {
    const auto& k = keys[s];
    const auto first = std::lower_bound(k.begin() + from, k.begin() + to, lo);
    const auto last = std::lower_bound(first, k.begin() + to, hi);
    return {static_cast<std::size_t>(first - k.begin()),
            static_cast<std::size_t>(last - k.begin())};
  }

  // A cell's cube: the key prefix names it, so the grid point of the key of any of its
  // particles, cut to the cell's depth, is its lower corner. (From the key, not the position:
  // keys may be kept from an earlier rebuild, see Simulation::rebuild, and the particles may
  // have left the cube since.)
  void set_geometry(Cell& cell) const {
    const double cell_cells = static_cast<double>(kIntegerGridSize >> cell.depth);
    cell.side = frame.side * cell_cells / kIntegerGridSize;
    for (int s = 0; s < kNumSpecies; ++s) {
      if (cell.end[s] == cell.begin[s]) continue;
      const auto g = peano_hilbert_point(keys[s][cell.begin[s]]);
      const int shift = kKeyBitsPerDimension - cell.depth;
      for (int k = 0; k < 3; ++k)
        cell.lower[k] = frame.origin[k] + static_cast<double>((g[k] >> shift) << shift) *
                                              frame.side / kIntegerGridSize;
      return;
    }
  }

  void split(int index) {
    set_geometry(tree.cells[index]);
    const Cell cell = tree.cells[index];
    bool forced = false;
    if (must_split) {
      std::uint64_t first = ~std::uint64_t{0}, last = 0;
      for (int s = 0; s < kNumSpecies; ++s)
        if (cell.end[s] > cell.begin[s]) {
          first = std::min(first, keys[s][cell.begin[s]]);
          last = std::max(last, keys[s][cell.end[s] - 1]);
        }
      forced = first <= last && must_split(first, last);
    }
    if ((cell.count() <= max_particles && !forced) || cell.depth == kKeyBitsPerDimension) {
      tree.top_level.push_back(index);
      return;
    }
    const std::uint64_t width = (cell.key_end - cell.key_begin) / 8;
    const int first = static_cast<int>(tree.cells.size());
    int made = 0;
    for (std::uint64_t octant = 0; octant < 8; ++octant) {
      Cell child;
      child.key_begin = cell.key_begin + octant * width;
      child.key_end = child.key_begin + width;
      child.depth = cell.depth + 1;
      child.parent = index;
      std::size_t n = 0;
      for (int s = 0; s < kNumSpecies; ++s) {
        auto [b, e] = range(s, child.key_begin, child.key_end, cell.begin[s], cell.end[s]);
        child.begin[s] = b;
        child.end[s] = e;
        n += e - b;
      }
      if (n == 0) continue;  // empty octants are no cells
      tree.cells.push_back(child);
      ++made;
    }
    tree.cells[index].first_child = first;
    tree.cells[index].children = made;
    for (int c = first; c < first + made; ++c) split(c);
  }
};

}  // namespace

CellTree build_cell_tree(const Particles& particles,
                         const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                         const IntegerFrame& frame, std::size_t max_particles,
                         const MustSplit& must_split) {
  Builder builder{particles, keys, frame, std::max<std::size_t>(max_particles, 1), must_split, {}};
  Cell root;
  root.key_begin = 0;
  root.key_end = std::uint64_t{1} << (3 * kKeyBitsPerDimension);
  for (int s = 0; s < kNumSpecies; ++s) {
    root.begin[s] = 0;
    root.end[s] = keys[s].size();
  }
  builder.tree.cells.push_back(root);
  builder.split(0);
  return std::move(builder.tree);
}

}  // namespace stardag
