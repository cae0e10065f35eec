// Sod (1978) shock tube in a rectangular periodic box [0,L) x W x W. Equal-mass particles
// on two cell-centred lattices: spacing d = 1/n for x < L/2 and 2d beyond, so the density
// ratio is exactly 8 (rho_R = rho_L / 8 = 0.125 in the classic set-up). The gap across each
// interface (x = L/2, and x = 0 = L through the periodic boundary) is 1.5 d, the mean of the
// two spacings. The width W = 2d * transverse_layers is tiled by both lattices. With L = 2
// (SWIFT's SodShock_3D geometry) the fastest wave, the shock at 1.84 for gamma = 5/3,
// travels 0.37 by t = 0.2, so |x - L/2| < 0.5 sees the central Riemann problem only.
#include <fmt/format.h>

#include <cmath>

#include "glass.hpp"
#include "lattice.hpp"
#include "stardag/ics.hpp"

namespace stardag::ics {

Snapshot sod(const Config& config) {
  const std::size_t n = detail::count(config, "n");
  const double length = config.real("ics.length");
  // Whole lattice layers along x in each half: n L / 2 dense ones, n L / 4 sparse ones.
  const double sparse_layers = static_cast<double>(n) * length / 4.0;
  const std::size_t nx = static_cast<std::size_t>(std::llround(sparse_layers));
  if (nx < 1 || std::abs(sparse_layers - static_cast<double>(nx)) > 1e-9 * sparse_layers)
    config.fail_value("ics.n", fmt::format("n * length / 4 = {} must be a whole number (of "
                                           "lattice layers in the sparse half)",
                                           sparse_layers));
  const std::size_t layers = detail::count(config, "transverse_layers");
  const double rho_left = config.real("ics.density_left");
  const double rho_right = rho_left / 8.0;
  const double gamma = detail::gamma(config);

  const double d = 1.0 / static_cast<double>(n);
  const double width = 2.0 * d * static_cast<double>(layers);
  const std::array<std::size_t, 3> left{2 * nx, 2 * layers, 2 * layers};
  const std::array<std::size_t, 3> right{nx, layers, layers};
  const std::size_t n_left = left[0] * left[1] * left[2];
  const std::size_t n_right = right[0] * right[1] * right[2];

  Snapshot snapshot;
  // The lattices' own extent, which equals length to rounding (checked above).
  const double interface = static_cast<double>(2 * nx) * d;
  snapshot.header.box_size = {2.0 * interface, width, width};
  ParticleStore& gas = detail::make_store(snapshot, Species::gas, n_left + n_right);
  if (config.string("ics.arrangement") == "glass") {
    // Each half its own periodic glass (seeds seed and seed + 1), side by side as SWIFT's
    // glass tubes; the interfaces need no gap, as the glasses have no planes to space.
    detail::GlassSettings settings = detail::glass_settings(config);
    detail::check_glass_axis(config, settings, layers, "ics.transverse_layers");
    const auto& box = snapshot.header.box_size;
    detail::fill_glass(gas, 0, left, d, {0.0, 0.0, 0.0}, box, settings);
    ++settings.seed;
    detail::fill_glass(gas, n_left, right, 2.0 * d, {interface, 0.0, 0.0}, box, settings);
  } else {
    detail::fill_lattice(gas, 0, left, d, {0.0, 0.0, 0.0});
    detail::fill_lattice(gas, n_left, right, 2.0 * d, {interface, 0.0, 0.0});
  }

  const double mass = rho_left * d * d * d;
  const double u_left = config.real("ics.pressure_left") / ((gamma - 1.0) * rho_left);
  const double u_right = config.real("ics.pressure_right") / ((gamma - 1.0) * rho_right);
  auto m = gas.real(Field::masses);
  auto u = gas.real(Field::internal_energy);
  auto rho = gas.real(Field::density);
  for (std::size_t i = 0; i < gas.size(); ++i) {
    const bool is_left = i < n_left;
    m[i] = mass;
    u[i] = is_left ? u_left : u_right;
    rho[i] = is_left ? rho_left : rho_right;
  }
  detail::set_smoothing_guess(config, gas);
  return snapshot;
}

}  // namespace stardag::ics
