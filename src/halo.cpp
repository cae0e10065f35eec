#include "stardag/halo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <type_traits>

#include "stardag/error.hpp"

namespace stardag {
namespace {

static_assert(std::is_trivially_copyable_v<CellBounds>);

int as_count(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("halo exchange: {} values in one message exceed MPI's int counts", n);
  return static_cast<int>(n);
}

// Every rank's cells, in rank order (collective).
std::vector<CellBounds> gather_bounds(const std::vector<CellBounds>& mine,
                                      std::vector<int>& first_of_rank, MPI_Comm comm) {
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  const int bytes = as_count(mine.size() * sizeof(CellBounds));
  std::vector<int> sizes(static_cast<std::size_t>(ranks)), offsets(static_cast<std::size_t>(ranks));
  MPI_Allgather(&bytes, 1, MPI_INT, sizes.data(), 1, MPI_INT, comm);
  std::size_t total = 0;
  first_of_rank.assign(static_cast<std::size_t>(ranks) + 1, 0);
  for (int r = 0; r < ranks; ++r) {
    offsets[static_cast<std::size_t>(r)] = as_count(total);
    total += static_cast<std::size_t>(sizes[static_cast<std::size_t>(r)]);
    first_of_rank[static_cast<std::size_t>(r) + 1] = static_cast<int>(total / sizeof(CellBounds));
  }
  std::vector<CellBounds> all(total / sizeof(CellBounds));
  MPI_Allgatherv(mine.data(), bytes, MPI_BYTE, all.data(), sizes.data(), offsets.data(), MPI_BYTE,
                 comm);
  return all;
}

// Smallest distance between the two boxes (minimum image if periodic).
double box_gap(const CellBounds& a, const CellBounds& b, const std::array<double, 3>& box) {
  double gap2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    double delta = 0.5 * (a.lo[k] + a.hi[k]) - 0.5 * (b.lo[k] + b.hi[k]);
    if (box[k] > 0.0) delta -= box[k] * std::nearbyint(delta / box[k]);
    const double gap =
        std::max(std::abs(delta) - 0.5 * (a.hi[k] - a.lo[k]) - 0.5 * (b.hi[k] - b.lo[k]), 0.0);
    gap2 += gap * gap;
  }
  return std::sqrt(gap2);
}

bool within_reach(const CellBounds& a, const CellBounds& b, const HaloOptions& options) {
  if (!a.has_gas || !b.has_gas) return false;
  const double reach = options.reach_factor * std::max(a.h_max, b.h_max) +
                       options.motion_fraction * (a.side + b.side);
  return box_gap(a, b, options.periodic_box) < reach;
}

template <typename T>
void exchange(const std::vector<T>& send, std::vector<T>& receive, int components,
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

std::vector<std::vector<KeyRange>> plan_halo(const std::vector<CellBounds>& mine,
                                             const HaloOptions& options, MPI_Comm comm) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::vector<int> first;
  const std::vector<CellBounds> all = gather_bounds(mine, first, comm);
  std::vector<std::vector<KeyRange>> send(static_cast<std::size_t>(ranks));
  for (int r = 0; r < ranks; ++r) {
    if (r == rank) continue;
    auto& ranges = send[static_cast<std::size_t>(r)];
    for (const CellBounds& cell : mine) {
      bool needed = options.gravity;
      for (int d = first[static_cast<std::size_t>(r)];
           d < first[static_cast<std::size_t>(r) + 1] && !needed; ++d)
        needed = options.hydro && within_reach(cell, all[static_cast<std::size_t>(d)], options);
      if (!needed) continue;
      if (!ranges.empty() && ranges.back().end == cell.key_begin)
        ranges.back().end = cell.key_end;  // adjacent cells: one range
      else
        ranges.push_back({cell.key_begin, cell.key_end});
    }
  }
  return send;
}

std::size_t import_halo(Particles& particles,
                        const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                        const std::vector<std::vector<KeyRange>>& send,
                        const std::array<bool, kNumSpecies>& species, MPI_Comm comm) {
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  std::size_t received_total = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!species[k]) continue;
    ParticleStore& store = particles[s];
    const auto& key = keys[k];
    // The indices to send, destination after destination, each in key order.
    std::vector<std::size_t> indices;
    std::vector<int> send_counts(static_cast<std::size_t>(ranks), 0);
    for (int r = 0; r < ranks; ++r)
      for (const KeyRange& range : send[static_cast<std::size_t>(r)]) {
        const auto first = std::lower_bound(key.begin(), key.end(), range.begin);
        const auto last = std::lower_bound(first, key.end(), range.end);
        for (auto it = first; it != last; ++it)
          indices.push_back(static_cast<std::size_t>(it - key.begin()));
        send_counts[static_cast<std::size_t>(r)] += static_cast<int>(last - first);
      }
    std::vector<int> receive_counts(static_cast<std::size_t>(ranks), 0);
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, comm);
    const std::size_t received =
        std::accumulate(receive_counts.begin(), receive_counts.end(), std::size_t{0});
    ParticleStore incoming(s);
    incoming.resize(received);
    for (const FieldInfo& info : all_fields()) {
      if (!store.has(info.field)) continue;
      if (info.type == ValueType::id) {
        std::vector<std::uint64_t> out(indices.size()), in;
        for (std::size_t j = 0; j < indices.size(); ++j) out[j] = store.ids()[indices[j]];
        exchange(out, in, 1, send_counts, receive_counts, MPI_UINT64_T, comm);
        std::copy(in.begin(), in.end(), incoming.ids().begin());
      } else if (info.type == ValueType::integer) {
        const auto column = store.integer(info.field);
        std::vector<std::int64_t> out(indices.size()), in;
        for (std::size_t j = 0; j < indices.size(); ++j) out[j] = column[indices[j]];
        exchange(out, in, 1, send_counts, receive_counts, MPI_INT64_T, comm);
        std::copy(in.begin(), in.end(), incoming.integer(info.field).begin());
      } else {
        const auto column = store.real(info.field);
        const int c = info.components;
        std::vector<double> out(indices.size() * static_cast<std::size_t>(c)), in;
        for (std::size_t j = 0; j < indices.size(); ++j)
          for (int q = 0; q < c; ++q) out[c * j + q] = column[c * indices[j] + q];
        exchange(out, in, c, send_counts, receive_counts, MPI_DOUBLE, comm);
        std::copy(in.begin(), in.end(), incoming.real(info.field).begin());
      }
    }
    store.append(incoming);
    received_total += received;
  }
  return received_total;
}

}  // namespace stardag
