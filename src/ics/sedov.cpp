// Sedov-Taylor point blast (Sedov 1959) on a lattice: particles at i/n of the periodic unit
// box, so the centre 0.5 is a lattice point, and the energy E shared equally, as internal
// energy, by the particles of the central point and its whole nearest shells (the 33 of the
// default are the centre and the shells at 1, sqrt 2, sqrt 3 and 2 spacings), so the blast
// starts symmetric. On a glass (ics.arrangement) E goes to the particles nearest the centre.
// Everything else is cold: u from the background pressure.
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "glass.hpp"
#include "lattice.hpp"
#include "stardag/ics.hpp"

namespace stardag::ics {

namespace {

// The largest squared distance (in spacings) from the centre of the shells that hold the
// first `wanted` lattice points around it; an error unless they fill whole shells.
long long whole_shells(const Config& config, std::size_t n, std::size_t wanted) {
  const long long half = static_cast<long long>(n / 2);
  // Points per squared distance (in spacings) from the centre, for the shells that lie
  // wholly inside the box (squared distance below (n/2)^2; farther ones are cut by it).
  std::map<long long, std::size_t> shells;
  for (long long i = 1 - half; i < half; ++i)
    for (long long j = 1 - half; j < half; ++j)
      for (long long k = 1 - half; k < half; ++k)
        if (const long long s = i * i + j * j + k * k; s < half * half) ++shells[s];
  long long s_max = -1;
  std::vector<std::size_t> valid;  // cumulative counts of whole shells
  for (const auto& [s, points] : shells) {
    valid.push_back((valid.empty() ? 0 : valid.back()) + points);
    if (valid.back() == wanted) s_max = s;
  }
  if (s_max < 0) {
    const auto above = std::lower_bound(valid.begin(), valid.end(), wanted);
    std::string nearest;
    if (above != valid.begin()) nearest = std::to_string(*(above - 1));
    if (above != valid.end()) nearest += (nearest.empty() ? "" : " or ") + std::to_string(*above);
    config.fail_value("ics.injection_particles",
                      fmt::format("must fill whole shells around the centre (1, 7, 19, 27, 33, "
                                  "57, ...) inside the n = {} lattice; nearest: {}",
                                  n, nearest));
  }

  return s_max;
}

// Gives u_blast to the `wanted` particles nearest the box centre (ties to the lower index),
// u_background to the rest.
void inject_nearest_centre(ParticleStore& gas, std::size_t wanted, double u_blast,
                           double u_background) {
  std::vector<std::pair<double, std::size_t>> by_distance(gas.size());
  for (std::size_t p = 0; p < gas.size(); ++p) {
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double dx = gas.vec(Field::coordinates, p, k) - 0.5;
      r2 += dx * dx;
    }
    by_distance[p] = {r2, p};
  }
  const auto inside = static_cast<std::ptrdiff_t>(wanted);
  std::partial_sort(by_distance.begin(), by_distance.begin() + inside, by_distance.end());
  auto u = gas.real(Field::internal_energy);
  std::fill(u.begin(), u.end(), u_background);
  for (std::size_t i = 0; i < wanted; ++i) u[by_distance[i].second] = u_blast;
}

}  // namespace

Snapshot sedov(const Config& config) {
  const std::size_t n = detail::count(config, "n");
  const bool glass = config.string("ics.arrangement") == "glass";
  if (!glass && n % 2 != 0)
    config.fail_value("ics.n", "must be even, so that the centre is a lattice point");
  const long long half = static_cast<long long>(n / 2);
  const double density = config.real("ics.density");
  const double gamma = detail::gamma(config);

  const double d = 1.0 / static_cast<double>(n);
  const double mass = density * d * d * d;
  const double u_background = config.real("ics.pressure") / ((gamma - 1.0) * density);
  const std::size_t wanted = detail::count(config, "injection_particles");
  if (wanted > n * n * n)
    config.fail_value("ics.injection_particles",
                      fmt::format("exceeds the {} particles", n * n * n));
  const double u_blast = config.real("ics.energy") / (static_cast<double>(wanted) * mass);

  Snapshot snapshot;
  snapshot.header.box_size = {1.0, 1.0, 1.0};
  ParticleStore& gas = detail::make_store(snapshot, Species::gas, n * n * n);
  auto u = gas.real(Field::internal_energy);
  if (glass) {
    const detail::GlassSettings settings = detail::glass_settings(config);
    detail::check_glass_axis(config, settings, n, "ics.n");
    detail::fill_glass(gas, 0, {n, n, n}, d, {0.0, 0.0, 0.0}, snapshot.header.box_size, settings);
    inject_nearest_centre(gas, wanted, u_blast, u_background);
  } else {
    const long long s_max = whole_shells(config, n, wanted);
    detail::fill_lattice(gas, 0, {n, n, n}, d, {0.0, 0.0, 0.0}, 0.0);
    std::size_t p = 0;
    for (long long i = -half; i < half; ++i)
      for (long long j = -half; j < half; ++j)
        for (long long k = -half; k < half; ++k, ++p)
          u[p] = i * i + j * j + k * k <= s_max ? u_blast : u_background;
  }
  for (double& m : gas.real(Field::masses)) m = mass;
  for (double& rho : gas.real(Field::density)) rho = density;
  detail::set_smoothing_guess(config, gas);
  return snapshot;
}

}  // namespace stardag::ics
