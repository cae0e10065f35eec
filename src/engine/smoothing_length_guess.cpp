// First guesses of the smoothing lengths of gas without them, from the mean density of
// the cells a one-rank run would have.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "stardag/particle_exchange.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

bool Simulation::guess_missing_smoothing_lengths(double neighbours) {
  ParticleStore& gas = state_.particles[Species::gas];
  auto h = gas.real(Field::smoothing_length);
  const auto mass = gas.real(Field::masses);
  const int g = static_cast<int>(Species::gas);
  // A cell's cube can hold much more than the gas's volume (a thin periodic slab); in a
  // periodic box the guess stays under half the shortest side, the most SPH allows.
  double cap = std::numeric_limits<double>::infinity();
  if (periodic_box_[0] > 0.0)
    cap = 0.45 * std::min({periodic_box_[0], periodic_box_[1], periodic_box_[2]});
  // As Gadget-2 seeds h from the tree node around a particle: the kernel volume that holds
  // `neighbours` masses at the cell's mean density. The first density loop iterates from it.
  const auto guess = [&](double m, double rho) {
    return std::min(cap, std::cbrt(3.0 * neighbours * m / (4.0 * std::numbers::pi * rho)));
  };
  if (stable_keys_) return guess_in_order_leaves(guess);
  int missing = 0;
  // local_cell_ covers the top-level cells of a rank with particles; one whose domain holds
  // none (all gas clustered in another's) has an empty list, and nothing to guess.
  for (std::size_t c = 0; c < local_cell_.size(); ++c) {
    const Cell& cell = cells_.cells[cells_.top_level[c]];
    if (!local_cell_[c] || cell.end[g] == cell.begin[g]) continue;
    bool any = false;
    double cell_mass = 0.0;
    for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i) {
      any = any || !(h[i] > 0.0);
      cell_mass += mass[i];
    }
    if (!any) continue;
    missing = 1;
    const double rho = cell_mass / (cell.side * cell.side * cell.side);
    for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i)
      if (!(h[i] > 0.0)) h[i] = guess(mass[i], rho);
  }
  int any_rank = 0;
  MPI_Allreduce(&missing, &any_rank, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return any_rank != 0;
}

bool Simulation::guess_in_order_leaves(
    const std::function<double(double mass, double rho)>& guess) {
  // The guesses one rank makes: from the mean density of its cells (order_leaves_), each
  // cell's gas mass summed in its store order, (key, ID). A cell's gas may lie on several
  // ranks, so the cells that need a guess have their gas masses summed by one rank each
  // (cell l by rank l mod ranks), which then shares the sums.
  ParticleStore& gas = state_.particles[Species::gas];
  auto h = gas.real(Field::smoothing_length);
  const auto mass = gas.real(Field::masses);
  const auto ids = gas.ids();
  const std::vector<int>& leaf_of = order_leaf_of_[static_cast<int>(Species::gas)];
  const std::size_t leaves = order_leaves_.size();
  std::vector<int> need(leaves, 0), need_all(leaves, 0);
  for (std::size_t i = 0; i < leaf_of.size(); ++i)
    if (leaf_of[i] >= 0 && !(h[i] > 0.0)) need[static_cast<std::size_t>(leaf_of[i])] = 1;
  MPI_Allreduce(need.data(), need_all.data(), static_cast<int>(leaves), MPI_INT, MPI_MAX,
                MPI_COMM_WORLD);
  if (std::find(need_all.begin(), need_all.end(), 1) == need_all.end()) return false;
  struct Entry {
    std::uint64_t key, id;
    double mass;
    std::int64_t leaf;
  };
  std::vector<std::vector<Entry>> outgoing(static_cast<std::size_t>(ranks_));
  for (std::size_t i = 0; i < leaf_of.size(); ++i) {
    const int l = leaf_of[i];
    if (l < 0 || !need_all[static_cast<std::size_t>(l)]) continue;
    outgoing[static_cast<std::size_t>(l % ranks_)].push_back(
        {keys_[static_cast<int>(Species::gas)][i], ids[i], mass[i], l});
  }
  std::vector<Entry> entries = exchange_values(outgoing, MPI_COMM_WORLD);
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.leaf != b.leaf ? a.leaf < b.leaf : a.key != b.key ? a.key < b.key : a.id < b.id;
  });
  std::vector<double> leaf_mass(leaves, 0.0), all_mass(leaves, 0.0);
  for (const Entry& e : entries) leaf_mass[static_cast<std::size_t>(e.leaf)] += e.mass;
  // One rank's sum and zeros elsewhere: the sum over ranks is exact.
  MPI_Allreduce(leaf_mass.data(), all_mass.data(), static_cast<int>(leaves), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
  for (std::size_t i = 0; i < leaf_of.size(); ++i) {
    if (leaf_of[i] < 0 || h[i] > 0.0) continue;
    const OrderLeaf& leaf = order_leaves_[static_cast<std::size_t>(leaf_of[i])];
    h[i] = guess(mass[i], all_mass[static_cast<std::size_t>(leaf_of[i])] /
                              (leaf.side * leaf.side * leaf.side));
  }
  return true;
}

}  // namespace stardag
