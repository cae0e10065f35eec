#include "stardag/domain.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "stardag/error.hpp"
#include "stardag/particle_exchange.hpp"

namespace stardag {
namespace {

int shift_of(int level) { return 3 * (kKeyBitsPerDimension - level); }

void check_level(int level) {
  if (level < 0 || level > kMaxDomainLevel)
    fail("domain decomposition: level {} outside 0..{}", level, kMaxDomainLevel);
}

void check_sizes(std::span<const double> values, int level, const char* what) {
  if (values.size() != cubes_of(level))
    fail("domain decomposition: {} {} for the {} cubes of level {}", values.size(), what,
         cubes_of(level), level);
}

void check_inputs(std::span<const double> costs, std::span<const double> counts, int level,
                  int ranks) {
  check_level(level);
  check_sizes(costs, level, "costs");
  check_sizes(counts, level, "counts");
  if (ranks < 1) fail("domain decomposition for {} ranks", ranks);
  for (std::size_t c = 0; c < costs.size(); ++c)
    if (!(std::isfinite(costs[c]) && costs[c] >= 0.0 && std::isfinite(counts[c]) &&
          counts[c] >= 0.0))
      fail("domain decomposition: cube {} has cost {} and {} particles", c, costs[c], counts[c]);
}

// MPI counts are ints: a message this large must be split (not needed below 2^31 values).
int as_count(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("domain exchange: {} values in one message exceed MPI's int counts", n);
  return static_cast<int>(n);
}

// The cut positions (cube indices, ranks + 1 of them) as cube owners.
Domains from_cuts(const std::vector<std::size_t>& cuts, int level, int ranks) {
  std::vector<int> owner(cubes_of(level), 0);
  for (int r = 0; r < ranks; ++r)
    std::fill(owner.begin() + static_cast<std::ptrdiff_t>(cuts[static_cast<std::size_t>(r)]),
              owner.begin() + static_cast<std::ptrdiff_t>(cuts[static_cast<std::size_t>(r) + 1]),
              r);
  return Domains(level, std::move(owner), ranks);
}

// Contiguous segments of at most `max_cost` cost and `max_count` particles (a cube above
// either alone in its segment), given the prefix sums of cost and count over the cubes.
// Greedy packing, each segment as long as the limits allow, is optimal for contiguous
// segments: it needs the fewest.
struct Limits {
  std::span<const double> cost, count;  // prefix sums, n + 1 values
  double max_cost, max_count;
  bool fit(std::size_t begin, std::size_t end) const {
    return cost[end] - cost[begin] <= max_cost && count[end] - count[begin] <= max_count;
  }
};

// The fewest segments that hold all cubes, counted up to `limit` + 1.
std::size_t segments_needed(const Limits& limits, std::size_t limit) {
  const std::size_t n = limits.cost.size() - 1;
  std::size_t segments = 0;
  for (std::size_t i = 0; i < n && segments <= limit; ++segments) {
    std::size_t j = i + 1;
    while (j < n && limits.fit(i, j + 1)) ++j;
    i = j;
  }
  return segments;
}

// first[k], k = 0..segments: the first cube from which k segments hold all the cubes that
// follow (greedy packing from the end, optimal as from the start; 0 where they hold all).
std::vector<std::size_t> suffix_starts(const Limits& limits, std::size_t segments) {
  const std::size_t n = limits.cost.size() - 1;
  std::vector<std::size_t> first(segments + 1, 0);
  first[0] = n;
  for (std::size_t k = 1; k <= segments; ++k) {
    std::size_t begin = first[k - 1];
    if (begin > 0) --begin;
    while (begin > 0 && limits.fit(begin - 1, first[k - 1])) --begin;
    first[k] = begin;
  }
  return first;
}

// Skilling's (2004) TransposetoAxes, for `bits` bits per axis: the inverse of the key
// transform in peano_hilbert.cpp.
std::array<std::uint32_t, 3> transpose_to_axes(std::array<std::uint32_t, 3> x, int bits) {
  if (bits == 0) return x;
  const std::uint32_t end = 2u << (bits - 1);
  std::uint32_t t = x[2] >> 1;  // Gray decode
  x[2] ^= x[1];
  x[1] ^= x[0];
  x[0] ^= t;
  for (std::uint32_t q = 2; q != end; q <<= 1) {  // undo the excess work
    const std::uint32_t p = q - 1;
    for (int i = 2; i >= 0; --i) {
      if (x[static_cast<std::size_t>(i)] & q) {
        x[0] ^= p;
      } else {
        t = (x[0] ^ x[static_cast<std::size_t>(i)]) & p;
        x[0] ^= t;
        x[static_cast<std::size_t>(i)] ^= t;
      }
    }
  }
  return x;
}

// The METIS graph of the non-empty cubes, in the CSR form METIS takes.
struct CubeGraph {
  std::vector<std::size_t> cube_of;  // cube index of each vertex, in key order
  std::vector<idx_t> xadj, adjncy, adjwgt, vwgt;
  idx_t ncon = 1;
};

CubeGraph cube_graph(std::span<const double> costs, std::span<const double> counts, int level,
                     bool periodic, bool count_constraint) {
  CubeGraph g;
  const std::size_t n = cubes_of(level);
  const std::uint32_t side = 1u << level;
  for (std::size_t c = 0; c < n; ++c)
    if (counts[c] > 0.0) g.cube_of.push_back(c);
  const std::size_t nv = g.cube_of.size();
  if (nv > static_cast<std::size_t>(std::numeric_limits<idx_t>::max() / 8))
    fail("domain.method metis: {} cubes are too many for METIS", nv);

  // Vertex index of each grid position (-1: empty cube).
  std::vector<idx_t> vertex_at(n, -1);
  std::vector<std::array<std::uint32_t, 3>> position(nv);
  const auto grid = [side](const std::array<std::uint32_t, 3>& x) {
    return (static_cast<std::size_t>(x[0]) * side + x[1]) * side + x[2];
  };
  for (std::size_t v = 0; v < nv; ++v) {
    position[v] = cube_coordinates(g.cube_of[v], level);
    vertex_at[grid(position[v])] = static_cast<idx_t>(v);
  }

  // Weights are integers for METIS: scaled so that their sums stay far below 2^31.
  constexpr double kWeightSum = 67108864.0;  // 2^26
  const auto weight = [](double value, double scale) {
    return static_cast<idx_t>(std::max(1.0, std::round(value * scale)));
  };
  double cost_sum = 0.0, count_sum = 0.0;
  for (std::size_t c : g.cube_of) {
    cost_sum += std::max(costs[c], 0.0);
    count_sum += counts[c];
  }
  const double cost_scale = cost_sum > 0.0 ? kWeightSum / cost_sum : 0.0;
  const double count_scale = std::min(1.0, kWeightSum / count_sum);
  g.ncon = count_constraint ? 2 : 1;
  g.vwgt.reserve(nv * static_cast<std::size_t>(g.ncon));
  for (std::size_t c : g.cube_of) {
    g.vwgt.push_back(weight(std::max(costs[c], 0.0), cost_scale));
    if (count_constraint) g.vwgt.push_back(weight(counts[c], count_scale));
  }

  // Face neighbours; at levels 0 and 1 a periodic box makes a cube its own neighbour, or the
  // same neighbour twice (both faces then count).
  std::vector<std::pair<idx_t, double>> edges;  // (neighbour, traffic) of all vertices
  g.xadj.assign(nv + 1, 0);
  for (std::size_t v = 0; v < nv; ++v) {
    const std::size_t first = edges.size();
    for (int axis = 0; axis < 3; ++axis)
      for (int step : {-1, 1}) {
        std::array<std::uint32_t, 3> x = position[v];
        const std::int64_t moved = static_cast<std::int64_t>(x[axis]) + step;
        if (moved < 0 || moved >= side) {
          if (!periodic) continue;
          x[axis] = static_cast<std::uint32_t>((moved + side) % side);
        } else {
          x[axis] = static_cast<std::uint32_t>(moved);
        }
        const idx_t u = vertex_at[grid(x)];
        if (u < 0 || u == static_cast<idx_t>(v)) continue;
        const double traffic = std::min(counts[g.cube_of[v]], counts[g.cube_of[u]]);
        auto same = std::find_if(edges.begin() + static_cast<std::ptrdiff_t>(first), edges.end(),
                                 [u](const auto& e) { return e.first == u; });
        if (same != edges.end())
          same->second += traffic;
        else
          edges.emplace_back(u, traffic);
      }
    g.xadj[v + 1] = static_cast<idx_t>(edges.size());
  }
  double traffic_sum = 0.0;
  for (const auto& e : edges) traffic_sum += e.second;
  const double traffic_scale = traffic_sum > 0.0 ? std::min(1.0, kWeightSum / traffic_sum) : 1.0;
  g.adjncy.reserve(edges.size());
  g.adjwgt.reserve(edges.size());
  for (const auto& [u, traffic] : edges) {
    g.adjncy.push_back(u);
    g.adjwgt.push_back(weight(traffic, traffic_scale));
  }
  return g;
}

// Moves vertices off ranks holding more than `cap` particles: first to a neighbouring rank
// with room (the one sharing the most traffic), then, when no boundary vertex can go, to the
// emptiest rank with room. Stops where nothing fits (a single cube above the cap).
void enforce_cap(const CubeGraph& g, std::span<const double> counts, int ranks, double cap,
                 std::vector<idx_t>& part) {
  const std::size_t nv = g.cube_of.size();
  std::vector<double> load(static_cast<std::size_t>(ranks), 0.0);
  for (std::size_t v = 0; v < nv; ++v)
    load[static_cast<std::size_t>(part[v])] += counts[g.cube_of[v]];
  const auto count_of = [&](std::size_t v) { return counts[g.cube_of[v]]; };
  for (int r = 0; r < ranks; ++r) {
    auto& mine = load[static_cast<std::size_t>(r)];
    bool moved = true;
    while (mine > cap && moved) {
      moved = false;
      for (std::size_t v = 0; v < nv && mine > cap; ++v) {
        if (part[v] != r) continue;
        // The neighbouring rank with room that v shares the most traffic with.
        idx_t best = -1;
        idx_t best_traffic = 0;
        for (idx_t e = g.xadj[v]; e < g.xadj[v + 1]; ++e) {
          const idx_t s = part[static_cast<std::size_t>(g.adjncy[static_cast<std::size_t>(e)])];
          if (s == r || load[static_cast<std::size_t>(s)] + count_of(v) > cap) continue;
          idx_t traffic = 0;
          for (idx_t f = g.xadj[v]; f < g.xadj[v + 1]; ++f)
            if (part[static_cast<std::size_t>(g.adjncy[static_cast<std::size_t>(f)])] == s)
              traffic += g.adjwgt[static_cast<std::size_t>(f)];
          if (traffic > best_traffic) {
            best = s;
            best_traffic = traffic;
          }
        }
        if (best < 0) continue;
        part[v] = best;
        mine -= count_of(v);
        load[static_cast<std::size_t>(best)] += count_of(v);
        moved = true;
      }
    }
    for (std::size_t v = 0; v < nv && mine > cap; ++v) {
      if (part[v] != r) continue;
      const auto emptiest =
          static_cast<idx_t>(std::min_element(load.begin(), load.end()) - load.begin());
      if (emptiest == r || load[static_cast<std::size_t>(emptiest)] + count_of(v) > cap) continue;
      part[v] = emptiest;
      mine -= count_of(v);
      load[static_cast<std::size_t>(emptiest)] += count_of(v);
    }
  }
}

// The partition of the non-empty cubes' graph into `ranks` parts (ranks > 1).
std::vector<idx_t> metis_parts(const CubeGraph& g, std::span<const double> counts, int ranks,
                               double max_count) {
  const std::size_t nv = g.cube_of.size();
  std::vector<idx_t> part(nv, 0);
  if (nv <= static_cast<std::size_t>(ranks)) {
    // No more cubes than ranks: one each (METIS wants more vertices than parts).
    std::iota(part.begin(), part.end(), idx_t{0});
    return part;
  }
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = 2718281;  // fixed: the same partition on every run
  options[METIS_OPTION_NUMBERING] = 0;
  idx_t vertices = static_cast<idx_t>(nv), ncon = g.ncon, parts = ranks, cut = 0;
  real_t balance[2] = {1.03f, 1.03f};  // METIS's default tolerance for the cost
  if (g.ncon == 2) {
    double total = 0.0;
    for (std::size_t c : g.cube_of) total += counts[c];
    balance[1] = static_cast<real_t>(std::max(1.03, max_count / (total / ranks)));
  }
  // METIS takes non-const pointers but does not write the graph.
  const int status = METIS_PartGraphKway(
      &vertices, &ncon, const_cast<idx_t*>(g.xadj.data()), const_cast<idx_t*>(g.adjncy.data()),
      const_cast<idx_t*>(g.vwgt.data()), nullptr, const_cast<idx_t*>(g.adjwgt.data()), &parts,
      nullptr, balance, options, &cut, part.data());
  if (status != METIS_OK)
    fail("domain.method metis: METIS_PartGraphKway failed (status {}) on {} cubes for {} ranks",
         status, nv, ranks);
  if (std::isfinite(max_count)) enforce_cap(g, counts, ranks, max_count, part);
  return part;
}

}  // namespace

std::array<std::uint32_t, 3> cube_coordinates(std::uint64_t cube, int level) {
  std::array<std::uint32_t, 3> x{0, 0, 0};
  for (int bit = level - 1; bit >= 0; --bit) {
    const std::uint64_t digit = cube >> (3 * bit);
    x[0] |= static_cast<std::uint32_t>((digit >> 2) & 1u) << bit;
    x[1] |= static_cast<std::uint32_t>((digit >> 1) & 1u) << bit;
    x[2] |= static_cast<std::uint32_t>(digit & 1u) << bit;
  }
  return transpose_to_axes(x, level);
}

std::uint64_t cube_index(const std::array<std::uint32_t, 3>& coordinates, int level) {
  const int s = kKeyBitsPerDimension - level;
  return peano_hilbert_key(coordinates[0] << s, coordinates[1] << s, coordinates[2] << s) >>
         shift_of(level);
}

Domains::Domains(int cube_level, std::vector<int> owners, int ranks)
    : level(cube_level), cube_owner(std::move(owners)), ranks_(ranks) {
  check_level(level);
  if (ranks < 1) fail("domain decomposition for {} ranks", ranks);
  if (cube_owner.size() != cubes_of(level))
    fail("domain decomposition: {} owners for the {} cubes of level {}", cube_owner.size(),
         cubes_of(level), level);
  for (int r : cube_owner)
    if (r < 0 || r >= ranks) fail("domain decomposition: owner {} outside 0..{}", r, ranks - 1);
  run_end_.resize(cube_owner.size());
  for (std::size_t c = cube_owner.size(); c-- > 0;)
    run_end_[c] = c + 1 < cube_owner.size() && cube_owner[c + 1] == cube_owner[c]
                      ? run_end_[c + 1]
                      : static_cast<std::uint32_t>(c + 1);
}

int Domains::single_owner(std::uint64_t begin, std::uint64_t end) const {
  end = std::min(end, kKeyEnd);
  if (begin >= end) return -1;
  const std::uint64_t first = begin >> shift(), last = (end - 1) >> shift();
  return run_end_[first] > last ? cube_owner[first] : -1;
}

std::vector<double> cube_costs(const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                               const ParticleCost& cost, int level, MPI_Comm comm) {
  check_level(level);
  const std::size_t cubes = cubes_of(level);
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
  return cut_domains(costs, costs, level, ranks, std::numeric_limits<double>::infinity());
}

Domains cut_domains(std::span<const double> costs, std::span<const double> counts, int level,
                    int ranks, double max_count) {
  check_inputs(costs, counts, level, ranks);
  const std::size_t n = costs.size();
  const auto segments = static_cast<std::size_t>(ranks);
  std::vector<double> cost_prefix(n + 1, 0.0), count_prefix(n + 1, 0.0);
  for (std::size_t c = 0; c < n; ++c) {
    cost_prefix[c + 1] = cost_prefix[c] + costs[c];
    count_prefix[c + 1] = count_prefix[c] + counts[c];
  }
  const double total = cost_prefix[n];
  Limits limits{cost_prefix, count_prefix, std::numeric_limits<double>::infinity(),
                std::max(max_count, 0.0)};

  // The cap, raised to the smallest one that contiguous segments can meet. Particle counts
  // are whole, so is that cap: bisect on integers.
  if (segments_needed(limits, segments) > segments) {
    double low = std::floor(limits.max_count), high = std::ceil(count_prefix[n]);
    while (high - low > 1.0) {
      limits.max_count = std::floor(0.5 * (low + high));
      if (segments_needed(limits, segments) <= segments)
        high = limits.max_count;
      else
        low = limits.max_count;
    }
    limits.max_count = high;
  }
  // The least largest segment cost those segments allow, to a thousandth of the mean: no cut
  // below may make a segment dearer, whatever its cost target says. Bisection from the mean
  // (any lower limit leaves a single cube above the mean, which sets the largest cost then)
  // to the mean plus the dearest cube (which greedy segments meet unless the cap binds).
  const double mean = total / ranks, tolerance = 1e-3 * mean;
  double low = mean, high = total;
  limits.max_cost = mean + *std::max_element(costs.begin(), costs.end());
  if (limits.max_cost < high && segments_needed(limits, segments) <= segments)
    high = limits.max_cost;
  while (high - low > tolerance) {
    limits.max_cost = 0.5 * (low + high);
    if (segments_needed(limits, segments) <= segments)
      high = limits.max_cost;
    else
      low = limits.max_cost;
  }
  limits.max_cost = high;
  const std::vector<std::size_t> suffix_first = suffix_starts(limits, segments);

  std::vector<std::size_t> cuts(segments + 1, n);
  cuts[0] = 0;
  std::size_t cube = 0;
  double running = 0.0;
  for (int r = 1; r < ranks; ++r) {
    // The segment from `begin` must reach `first`, so that the other ranks can hold the rest,
    // and may take the next cube while it keeps within the limits (or is the first one).
    const std::size_t begin = cuts[static_cast<std::size_t>(r) - 1];
    const std::size_t first = std::max(begin, suffix_first[static_cast<std::size_t>(ranks - r)]);
    const auto may_take = [&] {
      return cube < n && (cube == begin || limits.fit(begin, cube + 1));
    };
    // Within those bounds, advance while taking the next cube brings the running cost closer
    // to the target r / ranks of the total.
    const double target = total * r / ranks;
    while (cube < first ||
           (may_take() && std::abs(running + costs[cube] - target) <= std::abs(running - target))) {
      running += costs[cube];
      ++cube;
    }
    cuts[static_cast<std::size_t>(r)] = cube;
  }
  return from_cuts(cuts, level, ranks);
}

Domains partition_metis(std::span<const double> costs, std::span<const double> counts, int level,
                        int ranks, bool periodic, MPI_Comm comm, double max_count) {
  check_inputs(costs, counts, level, ranks);
  const std::size_t n = cubes_of(level);
  if (ranks == 1) return Domains(level, std::vector<int>(n, 0), 1);

  const bool capped = std::isfinite(max_count);
  // Rank 0 partitions; the others learn the outcome, an error included, so that none waits.
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::vector<std::size_t> cube_of;
  for (std::size_t c = 0; c < n; ++c)
    if (counts[c] > 0.0) cube_of.push_back(c);
  // Every rank must hold the same input (a different number of cubes would break the
  // broadcast below).
  long long extent[2] = {static_cast<long long>(cube_of.size()),
                         -static_cast<long long>(cube_of.size())};
  MPI_Allreduce(MPI_IN_PLACE, extent, 2, MPI_LONG_LONG, MPI_MAX, comm);
  if (extent[0] != -extent[1])
    fail("domain.method metis: the ranks disagree on the non-empty cubes ({} to {})", -extent[1],
         extent[0]);
  std::vector<idx_t> part(cube_of.size(), 0);
  std::string error;
  if (rank == 0) {
    try {
      const CubeGraph graph = cube_graph(costs, counts, level, periodic, capped);
      part = metis_parts(graph, counts, ranks, max_count);
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  int failed = error.empty() ? 0 : 1;
  MPI_Bcast(&failed, 1, MPI_INT, 0, comm);
  if (failed) {
    int length = static_cast<int>(error.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, comm);
    error.resize(static_cast<std::size_t>(length));
    MPI_Bcast(error.data(), length, MPI_CHAR, 0, comm);
    throw Error(error);
  }
  static_assert(sizeof(idx_t) == sizeof(std::int32_t));
  MPI_Bcast(part.data(), as_count(part.size()), MPI_INT32_T, 0, comm);

  // Empty cubes follow the nearest preceding non-empty one (the first ones the first).
  std::vector<int> owner(n, part.empty() ? 0 : static_cast<int>(part.front()));
  for (std::size_t v = 0; v < cube_of.size(); ++v) {
    const std::size_t end = v + 1 < cube_of.size() ? cube_of[v + 1] : n;
    std::fill(owner.begin() + static_cast<std::ptrdiff_t>(cube_of[v]),
              owner.begin() + static_cast<std::ptrdiff_t>(end), static_cast<int>(part[v]));
  }
  return Domains(level, std::move(owner), ranks);
}

double imbalance(std::span<const double> costs, const Domains& domains) {
  check_sizes(costs, domains.level, "costs");
  std::vector<double> per_rank(static_cast<std::size_t>(domains.ranks()), 0.0);
  for (std::size_t c = 0; c < costs.size(); ++c)
    per_rank[static_cast<std::size_t>(domains.cube_owner[c])] += costs[c];
  const double total = std::accumulate(per_rank.begin(), per_rank.end(), 0.0);
  if (!(total > 0.0)) return 1.0;
  return *std::max_element(per_rank.begin(), per_rank.end()) / (total / domains.ranks());
}

double largest_count(std::span<const double> counts, const Domains& domains) {
  check_sizes(counts, domains.level, "counts");
  std::vector<double> per_rank(static_cast<std::size_t>(domains.ranks()), 0.0);
  for (std::size_t c = 0; c < counts.size(); ++c)
    per_rank[static_cast<std::size_t>(domains.cube_owner[c])] += counts[c];
  return *std::max_element(per_rank.begin(), per_rank.end());
}

int domain_level(int configured, int ranks) {
  if (configured > 0) return configured;
  int level = 0;
  while (level < 7 && cubes_of(level) < 64 * static_cast<std::size_t>(std::max(ranks, 1))) ++level;
  return level;
}

DomainMethod domain_method(std::string_view name) {
  if (name == "peano_hilbert") return DomainMethod::peano_hilbert;
  if (name == "metis") return DomainMethod::metis;
  fail("domain.method: '{}' is not one of peano_hilbert, metis", name);
}

Domains decompose(DomainMethod method, std::span<const double> costs,
                  std::span<const double> counts, int level, int ranks, bool periodic,
                  double max_count, MPI_Comm comm) {
  if (method == DomainMethod::metis)
    return partition_metis(costs, counts, level, ranks, periodic, comm, max_count);
  Domains domains = cut_domains(costs, counts, level, ranks, max_count);
  std::vector<int> owner = domains.cube_owner;
  MPI_Bcast(owner.data(), as_count(owner.size()), MPI_INT, 0, comm);
  if (owner == domains.cube_owner) return domains;
  return Domains(level, std::move(owner), ranks);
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
    // When no particle of the species changes rank anywhere (always on one rank), the
    // exchange would copy every store into itself: skip it (the order would not change).
    unsigned long long leaving =
        store.size() - static_cast<std::size_t>(send_counts[static_cast<std::size_t>(rank)]);
    unsigned long long moving = 0;
    MPI_Allreduce(&leaving, &moving, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    if (moving == 0) continue;
    std::vector<std::size_t> order(store.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return destination[a] < destination[b]; });
    sent += leaving;
    ParticleStore incoming = exchange_particles(store, order, send_counts, comm);
    store = std::move(incoming);
  }
  return sent;
}

}  // namespace stardag
