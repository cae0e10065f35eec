// Reproducibility across ranks (see Simulation::stable_keys_): the cells a one-rank run would
// have, who owns their particles and how far they may have moved since the re-keying.
#include <mpi.h>

#include <algorithm>
#include <cmath>

#include "stardag/simulation.hpp"

namespace stardag {

void Simulation::make_order_leaves(
    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys) {
  // The one-rank tree (build_cell_tree without forced splits) level by level: a node splits
  // when all ranks together hold more than cell_max_particles_ of it, so each level costs
  // one sum of its open nodes' octant counts over the ranks. `keys` are every particle's
  // once (no copies yet), sorted per species.
  struct Node {
    std::uint64_t begin, end;
    int depth;
  };
  const std::size_t max_particles = std::max<std::size_t>(cell_max_particles_, 1);
  const auto count_in = [&keys](std::uint64_t begin, std::uint64_t end) {
    unsigned long long n = 0;
    for (const auto& k : keys)
      n += static_cast<unsigned long long>(std::lower_bound(k.begin(), k.end(), end) -
                                           std::lower_bound(k.begin(), k.end(), begin));
    return n;
  };
  const auto side_of = [this](int depth) {  // as set_geometry computes it
    const double cell_cells = static_cast<double>(kIntegerGridSize >> depth);
    return frame_.side * cell_cells / kIntegerGridSize;
  };
  order_leaves_.clear();
  std::vector<Node> open{{0, std::uint64_t{1} << (3 * kKeyBitsPerDimension), 0}};
  {
    unsigned long long mine = count_in(open[0].begin, open[0].end), total = 0;
    MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm_);
    if (total == 0) open.clear();
    if (total > 0 && total <= max_particles) {
      order_leaves_.push_back({open[0].begin, open[0].end, side_of(0)});
      open.clear();
    }
  }
  while (!open.empty()) {
    std::vector<unsigned long long> mine(8 * open.size()), total(8 * open.size());
    for (std::size_t n = 0; n < open.size(); ++n) {
      const std::uint64_t width = (open[n].end - open[n].begin) / 8;
      for (std::uint64_t o = 0; o < 8; ++o)
        mine[8 * n + o] = count_in(open[n].begin + o * width, open[n].begin + (o + 1) * width);
    }
    MPI_Allreduce(mine.data(), total.data(), static_cast<int>(mine.size()), MPI_UNSIGNED_LONG_LONG,
                  MPI_SUM, comm_);
    std::vector<Node> next;
    for (std::size_t n = 0; n < open.size(); ++n) {
      const std::uint64_t width = (open[n].end - open[n].begin) / 8;
      for (std::uint64_t o = 0; o < 8; ++o) {
        const unsigned long long count = total[8 * n + o];
        if (count == 0) continue;  // empty octants are no cells
        const Node child{open[n].begin + o * width, open[n].begin + (o + 1) * width,
                         open[n].depth + 1};
        if (count <= max_particles || child.depth == kKeyBitsPerDimension)
          order_leaves_.push_back({child.begin, child.end, side_of(child.depth)});
        else
          next.push_back(child);
      }
    }
    open = std::move(next);
  }
  std::sort(order_leaves_.begin(), order_leaves_.end(),
            [](const OrderLeaf& a, const OrderLeaf& b) { return a.key_begin < b.key_begin; });
  order_leaf_moved_.assign(order_leaves_.size(), 0.0);
  steps_since_rekey_ = 0;
}

void Simulation::assign_order_leaves() {
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    std::vector<int>& leaf = order_leaf_of_[k];
    leaf.assign(state_.particles[s].size(), -1);
    for (std::size_t c = 0; c < local_cell_.size(); ++c) {
      if (!local_cell_[c]) continue;
      const Cell& cell = cells_.cells[cells_.top_level[c]];
      for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) {
        const std::uint64_t key = keys_[k][i];
        const auto it =
            std::upper_bound(order_leaves_.begin(), order_leaves_.end(), key,
                             [](std::uint64_t x, const OrderLeaf& l) { return x < l.key_begin; });
        if (it != order_leaves_.begin() && key < std::prev(it)->key_end)
          leaf[i] = static_cast<int>(std::prev(it) - order_leaves_.begin());
      }
    }
  }
}

void Simulation::note_order_leaf_motion() {
  // What drift_cell adds to a one-rank cell: its fastest particle's speed (as the drifts see
  // it: the velocities are not kicked before every drift of the step is done) times dt.
  const double dt = timeline_.time(now_) - timeline_.time(drifted_to_);
  if (dt == 0.0 || order_leaves_.empty()) return;
  std::vector<double> fastest2(order_leaves_.size(), 0.0), all(order_leaves_.size(), 0.0);
  for (Species s : kAllSpecies) {
    const auto vel = state_.particles[s].real(Field::velocities);
    const std::vector<int>& leaf = order_leaf_of_[static_cast<int>(s)];
    for (std::size_t i = 0; i < leaf.size(); ++i) {
      if (leaf[i] < 0) continue;
      const double v2 = vel[3 * i] * vel[3 * i] + vel[3 * i + 1] * vel[3 * i + 1] +
                        vel[3 * i + 2] * vel[3 * i + 2];
      double& f = fastest2[static_cast<std::size_t>(leaf[i])];
      f = v2 > f ? v2 : f;
    }
  }
  MPI_Allreduce(fastest2.data(), all.data(), static_cast<int>(all.size()), MPI_DOUBLE, MPI_MAX,
                MPI_COMM_WORLD);
  for (std::size_t l = 0; l < all.size(); ++l) order_leaf_moved_[l] += std::sqrt(all[l]) * dt;
}

}  // namespace stardag
