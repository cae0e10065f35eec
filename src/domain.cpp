#include "stardag/domain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "stardag/error.hpp"

namespace stardag {
namespace {

int shift_of(int level) { return 3 * (kKeyBitsPerDimension - level); }

// MPI counts are ints: a message this large must be split (not needed below 2^31 values).
int as_count(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("domain exchange: {} values in one message exceed MPI's int counts", n);
  return static_cast<int>(n);
}

template <typename T>
void exchange_column(const std::vector<T>& send, std::vector<T>& receive, int components,
                     const std::vector<int>& send_counts, const std::vector<int>& receive_counts,
                     MPI_Datatype type, MPI_Comm comm) {
  const std::size_t ranks = send_counts.size();
  std::vector<int> sc(ranks), rc(ranks), sd(ranks, 0), rd(ranks, 0);
  for (std::size_t r = 0; r < ranks; ++r) {
    sc[r] = send_counts[r] * components;
    rc[r] = receive_counts[r] * components;
    if (r > 0) {
      sd[r] = sd[r - 1] + sc[r - 1];
      rd[r] = rd[r - 1] + rc[r - 1];
    }
  }
  receive.resize(static_cast<std::size_t>(rd[ranks - 1] + rc[ranks - 1]));
  MPI_Alltoallv(send.data(), sc.data(), sd.data(), type, receive.data(), rc.data(), rd.data(), type,
                comm);
}

}  // namespace

int Domains::owner(std::uint64_t key) const {
  const auto it = std::upper_bound(cuts.begin(), cuts.end(), key);
  return static_cast<int>(it - cuts.begin()) - 1;
}

std::vector<double> cube_costs(const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                               const ParticleCost& cost, int level, MPI_Comm comm) {
  const std::size_t cubes = std::size_t{1} << (3 * level);
  std::vector<double> local(cubes, 0.0), global(cubes, 0.0);
  for (Species s : kAllSpecies) {
    const auto& k = keys[static_cast<int>(s)];
    for (std::size_t i = 0; i < k.size(); ++i)
      local[k[i] >> shift_of(level)] += cost ? cost(s, i) : 1.0;
  }
  MPI_Allreduce(local.data(), global.data(), as_count(cubes), MPI_DOUBLE, MPI_SUM, comm);
  return global;
}

Domains cut_domains(std::span<const double> costs, int level, int ranks) {
  Domains domains;
  domains.cuts.assign(static_cast<std::size_t>(ranks) + 1, kKeyEnd);
  domains.cuts[0] = 0;
  const double total = std::accumulate(costs.begin(), costs.end(), 0.0);
  std::size_t cube = 0;
  double running = 0.0;
  for (int r = 1; r < ranks; ++r) {
    const double target = total * r / ranks;
    // Advance while taking the next cube brings the running cost closer to the target.
    while (cube < costs.size() &&
           std::abs(running + costs[cube] - target) <= std::abs(running - target)) {
      running += costs[cube];
      ++cube;
    }
    domains.cuts[static_cast<std::size_t>(r)] = static_cast<std::uint64_t>(cube) << shift_of(level);
  }
  return domains;
}

double imbalance(std::span<const double> costs, int level, const Domains& domains) {
  std::vector<double> per_rank(static_cast<std::size_t>(domains.ranks()), 0.0);
  for (std::size_t c = 0; c < costs.size(); ++c)
    per_rank[static_cast<std::size_t>(
        domains.owner(static_cast<std::uint64_t>(c) << shift_of(level)))] += costs[c];
  const double total = std::accumulate(per_rank.begin(), per_rank.end(), 0.0);
  if (!(total > 0.0)) return 1.0;
  return *std::max_element(per_rank.begin(), per_rank.end()) / (total / domains.ranks());
}

std::size_t migrate(Particles& particles,
                    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                    const Domains& domains, MPI_Comm comm) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  if (domains.ranks() != ranks)
    fail("domain decomposition for {} ranks used on {}", domains.ranks(), ranks);
  std::size_t sent = 0;
  for (Species s : kAllSpecies) {
    ParticleStore& store = particles[s];
    const auto& k = keys[static_cast<int>(s)];
    // Order the particles by destination (stably), so that each destination's are contiguous.
    std::vector<int> destination(store.size());
    std::vector<int> send_counts(static_cast<std::size_t>(ranks), 0);
    for (std::size_t i = 0; i < store.size(); ++i) {
      destination[i] = domains.owner(k[i]);
      ++send_counts[static_cast<std::size_t>(destination[i])];
    }
    std::vector<std::size_t> order(store.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return destination[a] < destination[b]; });
    store.permute(order);
    sent += store.size() - static_cast<std::size_t>(send_counts[static_cast<std::size_t>(rank)]);
    std::vector<int> receive_counts(static_cast<std::size_t>(ranks), 0);
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, comm);
    const std::size_t received =
        std::accumulate(receive_counts.begin(), receive_counts.end(), std::size_t{0});

    ParticleStore incoming(s);
    incoming.resize(received);
    for (const FieldInfo& info : all_fields()) {
      if (!store.has(info.field)) continue;
      if (info.type == ValueType::id) {
        const std::vector<std::uint64_t> send(store.ids().begin(), store.ids().end());
        std::vector<std::uint64_t> receive;
        exchange_column(send, receive, 1, send_counts, receive_counts, MPI_UINT64_T, comm);
        std::copy(receive.begin(), receive.end(), incoming.ids().begin());
      } else if (info.type == ValueType::integer) {
        const auto column = store.integer(info.field);
        const std::vector<std::int64_t> send(column.begin(), column.end());
        std::vector<std::int64_t> receive;
        exchange_column(send, receive, 1, send_counts, receive_counts, MPI_INT64_T, comm);
        std::copy(receive.begin(), receive.end(), incoming.integer(info.field).begin());
      } else {
        const auto column = store.real(info.field);
        const std::vector<double> send(column.begin(), column.end());
        std::vector<double> receive;
        exchange_column(send, receive, info.components, send_counts, receive_counts, MPI_DOUBLE,
                        comm);
        std::copy(receive.begin(), receive.end(), incoming.real(info.field).begin());
      }
    }
    store = std::move(incoming);
  }
  return sent;
}

}  // namespace stardag
