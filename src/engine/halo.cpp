#include "stardag/halo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <type_traits>

#include "stardag/error.hpp"
#include "stardag/particle_exchange.hpp"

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

double all_gap(const CellBounds& a, const CellBounds& b, const std::array<double, 3>& box) {
  CellBounds x = a, y = b;
  x.lo = a.all_lo;
  x.hi = a.all_hi;
  y.lo = b.all_lo;
  y.hi = b.all_hi;
  return box_gap(x, y, box);
}

bool within_gravity_reach(const CellBounds& a, const CellBounds& b, const HaloOptions& options) {
  return all_gap(a, b, options.periodic_box) < options.gravity_reach * (a.side + b.side);
}

bool within_reach(const CellBounds& a, const CellBounds& b, const HaloOptions& options) {
  if (!a.has_gas || !b.has_gas) return false;
  const double reach = options.reach_factor * std::max(a.h_max, b.h_max) +
                       options.motion_fraction * (a.side + b.side);
  return box_gap(a, b, options.periodic_box) < reach;
}

}  // namespace

HaloPlan plan_halo(const std::vector<CellBounds>& mine, const HaloOptions& options, MPI_Comm comm) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::vector<int> first;
  const std::vector<CellBounds> all = gather_bounds(mine, first, comm);
  HaloPlan plan;
  plan.whole.resize(static_cast<std::size_t>(ranks));
  plan.summarised.resize(static_cast<std::size_t>(ranks));
  const auto add = [](std::vector<KeyRange>& ranges, const CellBounds& cell) {
    if (!ranges.empty() && ranges.back().end == cell.key_begin)
      ranges.back().end = cell.key_end;  // adjacent cells: one range
    else
      ranges.push_back({cell.key_begin, cell.key_end});
  };
  for (int r = 0; r < ranks; ++r) {
    if (r == rank) continue;
    for (const CellBounds& cell : mine) {
      bool needed = false;
      for (int d = first[static_cast<std::size_t>(r)];
           d < first[static_cast<std::size_t>(r) + 1] && !needed; ++d) {
        const CellBounds& theirs = all[static_cast<std::size_t>(d)];
        needed = (options.hydro && within_reach(cell, theirs, options)) ||
                 (options.gravity && within_gravity_reach(cell, theirs, options));
      }
      if (needed)
        add(plan.whole[static_cast<std::size_t>(r)], cell);
      else if (options.gravity)
        add(plan.summarised[static_cast<std::size_t>(r)], cell);
    }
  }
  return plan;
}

void centre_of_mass(const Particles& particles,
                    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys, KeyRange range,
                    const std::array<double, 3>& box, std::array<double, 3>& position,
                    double& mass) {
  std::array<double, 3> sum{}, origin{};
  bool have_origin = false;
  mass = 0.0;
  for (Species s : kAllSpecies) {
    const auto& key = keys[static_cast<int>(s)];
    const ParticleStore& store = particles[s];
    const auto pos = store.real(Field::coordinates);
    const auto m = store.real(Field::masses);
    const auto first = std::lower_bound(key.begin(), key.end(), range.begin);
    const auto last = std::lower_bound(first, key.end(), range.end);
    for (auto it = first; it != last; ++it) {
      const std::size_t i = static_cast<std::size_t>(it - key.begin());
      if (!have_origin) {
        origin = {pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]};
        have_origin = true;
      }
      for (int k = 0; k < 3; ++k) {
        double d = pos[3 * i + k] - origin[k];
        if (box[k] > 0.0) d -= box[k] * std::nearbyint(d / box[k]);
        sum[k] += m[i] * d;
      }
      mass += m[i];
    }
  }
  for (int k = 0; k < 3; ++k) {
    position[k] = mass > 0.0 ? origin[k] + sum[k] / mass : origin[k];
    if (box[k] > 0.0) position[k] -= box[k] * std::floor(position[k] / box[k]);
  }
}

std::vector<std::vector<PseudoParticle>> pseudo_particles(
    const Particles& particles, const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
    const std::vector<std::vector<KeyRange>>& summarised, const std::array<double, 3>& box,
    int rank, std::uint64_t cube_width, const std::function<bool(std::uint64_t)>& owned) {
  // Ids far above any particle's: the top bit, the rank, a counter.
  std::uint64_t next = (std::uint64_t{1} << 63) | (static_cast<std::uint64_t>(rank) << 40);
  std::vector<std::vector<PseudoParticle>> out(summarised.size());
  for (std::size_t r = 0; r < summarised.size(); ++r)
    for (const KeyRange& range : summarised[r]) {
      // The range is a run of whole cells: walk it by octants of its cells. A cell's cube
      // is a key range whose width is a power of 8; its octants are its eighths.
      std::uint64_t key = range.begin;
      while (key < range.end) {
        // The largest aligned power-of-8 block starting at key that fits in the range.
        std::uint64_t width = cube_width;
        while (width > 1 && (key % width != 0 || key + width > range.end)) width >>= 3;
        const std::uint64_t octant = width >= 8 ? width / 8 : 1;
        for (std::uint64_t o = key; o < key + width && owned(key); o += octant) {
          PseudoParticle p;
          p.keys = {o, o + octant};
          centre_of_mass(particles, keys, p.keys, box, p.position, p.mass);
          if (p.mass > 0.0) {
            p.id = next++;
            out[r].push_back(p);
          }
        }
        key += width;
      }
    }
  return out;
}

std::size_t import_halo(Particles& particles,
                        const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                        const HaloPlan& plan, const std::array<bool, kNumSpecies>& species,
                        const std::array<double, 3>& box, std::uint64_t cube_width,
                        const std::function<bool(std::uint64_t)>& owned, const IntegerFrame& frame,
                        MPI_Comm comm) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  const auto pseudo =
      pseudo_particles(particles, keys, plan.summarised, box, rank, cube_width, owned);
  std::size_t received_total = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!species[k]) continue;
    ParticleStore& store = particles[s];
    const std::size_t own = store.size();
    const auto& key = keys[k];
    // The pseudo-particles travel as dark matter: appended for the exchange, dropped after.
    if (s == Species::dark_matter) {
      std::size_t n = 0;
      for (const auto& list : pseudo) n += list.size();
      store.resize(own + n);
      std::size_t j = own;
      for (const auto& list : pseudo)
        for (const PseudoParticle& p : list) {
          for (int q = 0; q < 3; ++q) store.real(Field::coordinates)[3 * j + q] = p.position[q];
          store.real(Field::masses)[j] = p.mass;
          store.ids()[j] = p.id;
          // The receiver sorts its copies by order key; with gravity the keys are made afresh
          // at every rebuild, so this is the key of the position, as for the real particles.
          const auto g = frame.to_grid(p.position.data());
          store.integer(Field::order_key)[j] =
              static_cast<std::int64_t>(peano_hilbert_key(g[0], g[1], g[2]));
          ++j;
        }
    }
    // The indices to send, destination after destination.
    std::vector<std::size_t> indices;
    std::vector<int> send_counts(static_cast<std::size_t>(ranks), 0);
    std::size_t next_pseudo = own;
    for (int r = 0; r < ranks; ++r) {
      for (const KeyRange& range : plan.whole[static_cast<std::size_t>(r)]) {
        const auto first = std::lower_bound(key.begin(), key.end(), range.begin);
        const auto last = std::lower_bound(first, key.end(), range.end);
        for (auto it = first; it != last; ++it)
          indices.push_back(static_cast<std::size_t>(it - key.begin()));
        send_counts[static_cast<std::size_t>(r)] += static_cast<int>(last - first);
      }
      if (s == Species::dark_matter)
        for (std::size_t p = 0; p < pseudo[static_cast<std::size_t>(r)].size(); ++p) {
          indices.push_back(next_pseudo++);
          ++send_counts[static_cast<std::size_t>(r)];
        }
    }
    const ParticleStore incoming = exchange_particles(store, indices, send_counts, comm);
    const std::size_t received = incoming.size();
    if (store.size() != own) store.resize(own);
    store.append(incoming);
    received_total += received;
  }
  return received_total;
}

}  // namespace stardag
