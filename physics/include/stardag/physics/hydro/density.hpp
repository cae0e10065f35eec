#pragma once
// The SPH density loop for one target particle: rho_i = sum_j m_j W(r_ij, h_i) over the
// gather neighbours r_ij < h_i (self included), with what the smoothing-length iteration,
// the grad-h terms (Springel & Hernquist 2002) and the Balsara (1995) switch need from the
// same pass.
#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "stardag/physics/hydro/neighbours.hpp"

namespace stardag::physics::hydro {

// Read-only particle data of the density loop, all indexed alike (targets and neighbours
// come from the same arrays: the engine's local gas plus imported boundary gas).
struct DensityParticles {
  std::span<const double> positions;   // x0 y0 z0 x1 ..., inside [0, box) when periodic
  std::span<const double> velocities;  // predicted (drifted) velocities, interleaved alike
  std::span<const double> masses;
};

// The sums of one target at one trial h. Additive over candidate ranges: the sums of two
// disjoint sets of neighbours add up to those of their union.
struct DensitySums {
  double rho = 0.0;                // sum_j m_j W(r_ij, h)
  double drho_dh = 0.0;            // sum_j m_j dW/dh (r_ij, h)
  double neighbours = 0.0;         // number of particles with r_ij < h, self included
  double div_v = 0.0;              // sum_j m_j v_ij . grad_i W_ij; div v = -div_v / rho
  std::array<double, 3> curl_v{};  // sum_j m_j v_ij x grad_i W_ij; curl v = curl_v / rho

  DensitySums& operator+=(const DensitySums& o) {
    rho += o.rho;
    drho_dh += o.drho_dh;
    neighbours += o.neighbours;
    div_v += o.div_v;
    for (int k = 0; k < 3; ++k) curl_v[k] += o.curl_v[k];
    return *this;
  }

  // Mass inside the kernel, (4 pi / 3) h^3 rho: what the smoothing-length equation fixes.
  double kernel_mass(double h) const;
  // Velocity divergence and curl magnitude of the target (Gadget-2's DivVel and CurlVel).
  double divergence() const { return -div_v / rho; }
  double curl() const;
  // Grad-h factor f = [1 + (h / (3 rho)) drho/dh]^-1 (Springel & Hernquist 2002).
  double grad_h_factor(double h) const { return 1.0 / (1.0 + h * drho_dh / (3.0 * rho)); }
};

// The density sums of particle i with support radius h over the candidates, which must hold
// every particle within h of i (more is fine: the loop cuts at r < h; i itself must be among
// them, as it is when its own cell is a candidate). `box` as in MinimumImage. With
// CandidateCells, cells whose box lies farther than h from i are skipped.
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         std::span<const IndexRange> candidates, const std::array<double, 3>& box);
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const CandidateList& candidates, const std::array<double, 3>& box);
// The neighbours one density loop found (indices and squared distances, in the loop's
// order) within kNeighbourCacheReach times its h: sums at any h up to that radius are sums
// over the entries within h, in the same order, bit for bit those of a fresh loop. Newton
// steps that shrink h, or grow it by less than 1%, then cost no search.
inline constexpr double kNeighbourCacheReach = 1.01;
class NeighbourCache {
 public:
  void start(double radius, bool periodic) {
    radius_ = radius;
    periodic_ = periodic;
    indices_.clear();
    squared_distances_.clear();
  }
  void add(const std::size_t* js, const double* r2, std::size_t n) {
    indices_.insert(indices_.end(), js, js + n);
    squared_distances_.insert(squared_distances_.end(), r2, r2 + n);
  }
  double radius() const { return radius_; }
  bool periodic() const { return periodic_; }  // whether the pairs needed the minimum image
  std::size_t size() const { return indices_.size(); }
  const std::size_t* indices() const { return indices_.data(); }
  const double* squared_distances() const { return squared_distances_.data(); }

 private:
  double radius_ = 0.0;
  bool periodic_ = false;
  std::vector<std::size_t> indices_;
  std::vector<double> squared_distances_;
};

// The same over a packed list (PackedCandidates::pack, reach h for i's group), keeping the
// neighbours in `cache` if given; the list must then reach kNeighbourCacheReach h.
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const PackedCandidates& candidates, const std::array<double, 3>& box,
                         NeighbourCache* cache = nullptr);
// The sums at h <= cache.radius() from a cache filled for the same particle i, positions and
// velocities unchanged since.
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         const NeighbourCache& cache, const std::array<double, 3>& box);
// The same, building the list (for tests and occasional callers).
DensitySums density_sums(const DensityParticles& particles, std::size_t i, double h,
                         std::span<const CandidateCell> candidates,
                         const std::array<double, 3>& box);

}  // namespace stardag::physics::hydro
