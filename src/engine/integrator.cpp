// The leapfrog for one particle: whether its step ends now, its middle time, its largest
// step, its acceleration and its kick.
#include <mpi.h>

#include <algorithm>
#include <cmath>

#include "simulation_detail.hpp"
#include "stardag/error.hpp"
#include "stardag/halo.hpp"
#include "stardag/physics/gravity/timestep.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/simulation.hpp"
#include "stardag/tasks/step_graph.hpp"

namespace stardag {

bool Simulation::active(const ParticleStore& store, std::size_t i) const {
  return store.integer(Field::step_begin)[i] + step_length(store.integer(Field::time_bin)[i]) ==
         now_;
}

double Simulation::step_middle_time(const ParticleStore& store, std::size_t i) const {
  const Tick begin = store.integer(Field::step_begin)[i];
  const double t0 = timeline_.time(begin);
  return t0 + 0.5 * (timeline_.time(begin + step_length(store.integer(Field::time_bin)[i])) - t0);
}

double Simulation::max_step_of(const ParticleStore& store, std::size_t i) const {
  double dt = max_step_;
  if (gravity_) {
    const std::array<double, 3> a = total_acceleration(store, i);
    dt = std::min(dt, physics::gravity::gravity_timestep(
                          gravity_->timestep_eta(), gravity_->softening(store.species()),
                          std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])));
  }
  if (hydro_ && store.species() == Species::gas) dt = std::min(dt, hydro_->courant_step(store, i));
  return dt;
}

std::array<double, 3> Simulation::total_acceleration(const ParticleStore& store,
                                                     std::size_t i) const {
  const double* g = &store.real(Field::acceleration)[3 * i];
  if (!hydro_ || store.species() != Species::gas) return {g[0], g[1], g[2]};
  const double* h = &store.real(Field::hydro_acceleration)[3 * i];
  return {g[0] + h[0], g[1] + h[1], g[2] + h[2]};
}

void Simulation::kick_particle(ParticleStore& store, std::size_t i, double dt) const {
  const std::array<double, 3> a = total_acceleration(store, i);
  physics::kick(&store.real(Field::velocities)[3 * i], a.data(), dt);
  if (!hydro_ || store.species() != Species::gas) return;
  // Entropy is kicked like the velocity (Gadget-2), but never by more than halving it in one
  // half step: a large viscous cooling rate from a noisy force must not make it negative.
  double& entropy = store.real(Field::entropy)[i];
  const double change = store.real(Field::entropy_rate)[i] * dt;
  entropy = change > -0.5 * entropy ? entropy + change : 0.5 * entropy;
}

}  // namespace stardag
