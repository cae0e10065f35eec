// Uniform box: a cell-centred cubic lattice of spacing box_x / n, each particle optionally
// displaced at random within its own lattice cell (a stratified "jittered" lattice).
#include <fmt/format.h>

#include <cmath>

#include "glass.hpp"
#include "lattice.hpp"
#include "stardag/ics.hpp"

namespace stardag::ics {

Snapshot uniform(const Config& config) {
  const std::size_t n = detail::count(config, "n");
  const std::array<double, 3> box = detail::box_from_config(config, 1.0);
  const double density = config.real("ics.density");
  const double jitter = config.real("ics.jitter");
  const Species species =
      config.string("ics.species") == "gas" ? Species::gas : Species::dark_matter;

  // Equal spacing on all axes keeps the density uniform, so y and z must hold whole layers.
  const double spacing = box[0] / static_cast<double>(n);
  std::array<std::size_t, 3> counts{n, n, n};
  for (int d = 1; d < 3; ++d) {
    const double layers = box[d] / spacing;
    counts[d] = static_cast<std::size_t>(std::llround(layers));
    if (counts[d] < 1 || std::abs(layers - static_cast<double>(counts[d])) > 1e-9 * layers)
      config.fail_value("ics.box_size",
                        fmt::format("side {} holds {} lattice spacings of box_x / n = {}; it "
                                    "must hold a whole number",
                                    "xyz"[d], layers, spacing));
  }

  Snapshot snapshot;
  snapshot.header.box_size = box;
  ParticleStore& store = detail::make_store(snapshot, species, counts[0] * counts[1] * counts[2]);
  const bool glass = config.string("ics.arrangement") == "glass";
  if (glass && jitter > 0.0)
    config.fail_value("ics.jitter", "displaces lattice points; a glass has none (leave it 0)");
  if (glass) {
    const detail::GlassSettings settings = detail::glass_settings(config);
    for (int d = 0; d < 3; ++d)
      detail::check_glass_axis(config, settings, counts[d], d == 0 ? "ics.n" : "ics.box_size");
    detail::fill_glass(store, 0, counts, spacing, {0.0, 0.0, 0.0}, box, settings);
  } else {
    detail::fill_lattice(store, 0, counts, spacing, {0.0, 0.0, 0.0});
  }

  if (jitter > 0.0) {
    detail::Random random(static_cast<std::uint64_t>(config.integer("ics.seed")));
    for (std::size_t i = 0; i < store.size(); ++i)
      for (int d = 0; d < 3; ++d) {
        double& x = store.vec(Field::coordinates, i, d);
        x += jitter * (random.uniform() - 0.5) * spacing;
        // Rounding may put a particle of the last cell on the far face; wrap it.
        if (x >= box[d]) x -= box[d];
        if (x < 0.0) x += box[d];
      }
  }

  const double mass = density * spacing * spacing * spacing;
  for (double& m : store.real(Field::masses)) m = mass;
  if (species == Species::gas) {
    const double u = config.real("ics.internal_energy");
    for (double& e : store.real(Field::internal_energy)) e = u;
    for (double& rho : store.real(Field::density)) rho = density;
    detail::set_smoothing_guess(config, store);
  }
  return snapshot;
}

}  // namespace stardag::ics
