#include "stardag/physics/hydro/density.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <type_traits>

#include "pair_loop.hpp"
#include "stardag/error.hpp"
#include "stardag/physics/hydro/kernel.hpp"

namespace stardag::physics::hydro {

double DensitySums::kernel_mass(double h) const {
  return (4.0 * std::numbers::pi / 3.0) * h * h * h * rho;
}

double DensitySums::curl() const {
  return std::sqrt(curl_v[0] * curl_v[0] + curl_v[1] * curl_v[1] + curl_v[2] * curl_v[2]) / rho;
}

namespace {

// The running sums of one target, in kernel units (w, dw/dq), scaled by the powers of 1/h
// once at the end.
struct Accumulator {
  double rho = 0.0, drho = 0.0, count = 0.0, div = 0.0, cx = 0.0, cy = 0.0, cz = 0.0;

  DensitySums finish(double hinv) const {
    const double h3inv = kKernelNorm * hinv * hinv * hinv;
    const double h4inv = h3inv * hinv;
    DensitySums s;
    s.rho = rho * h3inv;
    s.drho_dh = drho * h4inv;
    s.neighbours = count;
    s.div_v = div * h4inv;
    s.curl_v = {cx * h4inv, cy * h4inv, cz * h4inv};
    return s;
  }
};

// Adds neighbours js (squared distances r2) to the sums, in their order: the same arithmetic
// whichever loop found them, so the sums do not depend on how. Those at h or beyond add
// exact zeros and are not counted.
template <bool kPeriodic>
STARDAG_HYDRO_INLINE void accumulate(const DensityParticles& p,
                                     const detail::Separation<kPeriodic>& sep, std::size_t i,
                                     double hinv, double h2, const std::size_t* js,
                                     const double* r2, std::size_t n, Accumulator& a) {
  const double* v = p.velocities.data();
  const double* m = p.masses.data();
  const double vxi = v[3 * i], vyi = v[3 * i + 1], vzi = v[3 * i + 2];
  double rho = a.rho, drho = a.drho, div = a.div, cx = a.cx, cy = a.cy, cz = a.cz;
  constexpr std::size_t kN = detail::kPairBatch;
  double dx[kN], dy[kN], dz[kN], mj[kN], dvx[kN], dvy[kN], dvz[kN];
  for (std::size_t t = 0; t < n; ++t) {
    const std::size_t j = js[t];
    dx[t] = sep(j, 0);
    dy[t] = sep(j, 1);
    dz[t] = sep(j, 2);
    mj[t] = m[j];
    dvx[t] = vxi - v[3 * j];
    dvy[t] = vyi - v[3 * j + 1];
    dvz[t] = vzi - v[3 * j + 2];
  }
  // Per-neighbour terms, branch-free so that the loop vectorises. grad_i W_ij =
  // norm h^-4 (dw/dq) (x_i - x_j) / r; the self term has r = 0 and dw/dq = 0, and
  // adding the least normal double to r (a no-op for any other r) keeps it 0 * finite.
  double w_m[kN], wh_m[kN], g_div[kN], g_x[kN], g_y[kN], g_z[kN];
  for (std::size_t t = 0; t < n; ++t) {
    const double r = std::sqrt(r2[t]);
    const double q = r * hinv;
    const KernelShape k = kernel_shape(q);
    const double g = mj[t] * k.dw / (r + std::numeric_limits<double>::min());
    w_m[t] = mj[t] * k.w;
    wh_m[t] = mj[t] * (3.0 * k.w + q * k.dw);  // dW/dh = -norm h^-4 (3 w + q dw/dq)
    g_div[t] = g * (dvx[t] * dx[t] + dvy[t] * dy[t] + dvz[t] * dz[t]);
    g_x[t] = g * (dvy[t] * dz[t] - dvz[t] * dy[t]);
    g_y[t] = g * (dvz[t] * dx[t] - dvx[t] * dz[t]);
    g_z[t] = g * (dvx[t] * dy[t] - dvy[t] * dx[t]);
  }
  for (std::size_t t = 0; t < n; ++t) {
    rho += w_m[t];
    drho -= wh_m[t];
    div += g_div[t];
    cx += g_x[t];
    cy += g_y[t];
    cz += g_z[t];
  }
  a.rho = rho;
  a.drho = drho;
  a.div = div;
  a.cx = cx;
  a.cy = cy;
  a.cz = cz;
  std::size_t inside = 0;
  for (std::size_t t = 0; t < n; ++t) inside += r2[t] < h2 ? 1 : 0;
  a.count += static_cast<double>(inside);
}

// The loop, instantiated for open and periodic boxes so the inner loop carries no test of
// the boundary kind. With a cache, the neighbours within kNeighbourCacheReach h are kept for
// re-summing at other trials: those beyond h add exact zeros here (w and dw/dq vanish).
template <bool kPeriodic, typename Candidates>
STARDAG_HYDRO_INLINE DensitySums sums_impl(const DensityParticles& p, std::size_t i, double h,
                                           const Candidates& candidates, const MinimumImage& image,
                                           NeighbourCache* cache = nullptr) {
  const double* x = p.positions.data();
  const double target[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
  const double hinv = 1.0 / h;
  const double h2 = h * h;
  const detail::Separation<kPeriodic> sep(x, target, image);
  Accumulator a;
  const double reach = cache ? kNeighbourCacheReach * h : h;
  const double reach2 = reach * reach;
  if (cache) cache->start(reach, kPeriodic);
  const auto keep = [reach2](std::size_t, double r2) STARDAG_HYDRO_LAMBDA { return r2 < reach2; };
  const auto batch = [&](const std::size_t* js, const double* r2, std::size_t n)
                         STARDAG_HYDRO_LAMBDA {
                           if (cache) cache->add(js, r2, n);
                           accumulate<kPeriodic>(p, sep, i, hinv, h2, js, r2, n, a);
                         };
  if constexpr (std::is_same_v<Candidates, PackedCandidates>)
    detail::for_each_packed(sep, candidates, keep, batch);
  else
    detail::for_each_batch(
        sep, candidates, [h2](double) STARDAG_HYDRO_LAMBDA { return h2; }, keep, batch);
  return a.finish(hinv);
}

// The sums at h <= cache.radius() from the cached neighbours within h, in their order.
template <bool kPeriodic>
STARDAG_HYDRO_INLINE DensitySums cached_impl(const DensityParticles& p, std::size_t i, double h,
                                             const NeighbourCache& cache,
                                             const MinimumImage& image) {
  const double* x = p.positions.data();
  const double target[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
  const double hinv = 1.0 / h;
  const double h2 = h * h;
  const detail::Separation<kPeriodic> sep(x, target, image);
  Accumulator a;
  constexpr std::size_t kN = detail::kPairBatch;
  alignas(64) std::size_t js[kN];
  alignas(64) double r2s[kN];
  const std::size_t* from_j = cache.indices();
  const double* from_r2 = cache.squared_distances();
  for (std::size_t first = 0; first < cache.size(); first += kN) {
    const std::size_t count = std::min(kN, cache.size() - first);
    std::size_t n = 0;
    for (std::size_t c = 0; c < count; ++c) {
      js[n] = from_j[first + c];
      r2s[n] = from_r2[first + c];
      n += from_r2[first + c] < h2 ? 1 : 0;
    }
    if (n > 0) accumulate<kPeriodic>(p, sep, i, hinv, h2, js, r2s, n, a);
  }
  return a.finish(hinv);
}

}  // namespace

STARDAG_HYDRO_CLONES
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         std::span<const IndexRange> candidates, const std::array<double, 3>& box) {
  const MinimumImage image(box);
  return image.periodic ? sums_impl<true>(particles, i, h, candidates, image)
                        : sums_impl<false>(particles, i, h, candidates, image);
}

STARDAG_HYDRO_CLONES
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const CandidateList& candidates, const std::array<double, 3>& box) {
  const MinimumImage image(box);
  return image.periodic ? sums_impl<true>(particles, i, h, candidates, image)
                        : sums_impl<false>(particles, i, h, candidates, image);
}

STARDAG_HYDRO_CLONES
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const PackedCandidates& candidates, const std::array<double, 3>& box,
                         NeighbourCache* cache) {
  const MinimumImage image(box);
  return image.periodic && candidates.wraps()
             ? sums_impl<true>(particles, i, h, candidates, image, cache)
             : sums_impl<false>(particles, i, h, candidates, image, cache);
}

STARDAG_HYDRO_CLONES
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const NeighbourCache& cache, const std::array<double, 3>& box) {
  if (!(h <= cache.radius()))
    fail("internal: density sums at h = {:g} from neighbours cached within {:g}", h,
         cache.radius());
  const MinimumImage image(box);
  return cache.periodic() ? cached_impl<true>(particles, i, h, cache, image)
                          : cached_impl<false>(particles, i, h, cache, image);
}

DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         std::span<const CandidateCell> candidates,
                         const std::array<double, 3>& box) {
  return density_sums(particles, i, h, CandidateList(candidates), box);
}

}  // namespace stardag::physics::hydro
