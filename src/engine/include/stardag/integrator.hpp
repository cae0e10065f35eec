#pragma once
// The leapfrog, in one place: whether a particle's step ends now, the middle of its step, how
// far between kicks its velocity (and any kicked quantity) is predicted, its acceleration
// (gravity's plus what modules add, e.g. SPH's for gas) and its kicks. The drift, the kicks,
// the statistics, the live snapshot and the modules' predictions all ask it, so comoving
// integration changes the factors here and nowhere else.
#include <array>
#include <vector>

#include "stardag/particles.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

// The ticks of a step in time bin `bin`; no step yet (bin -1): none.
inline Tick step_length(std::int64_t bin) {
  return bin < 0 ? 0 : Timeline::step_ticks(static_cast<int>(bin));
}

class Integrator {
 public:
  explicit Integrator(const Timeline& timeline) : timeline_(timeline) {}

  // Quantities a module integrates like the velocity, kicked by its rate over each half step:
  // for the species' particles, `value` += `rate` * dt, but never by more than halving it in
  // one half step when `at_most_halved` (SPH's entropy, whose viscous cooling rate from a noisy
  // force must not make it negative).
  struct KickedScalar {
    Field value, rate;
    bool at_most_halved = false;
  };
  // A module's share of the acceleration of a species' particles (a 3-vector field), added to
  // gravity's `acceleration` in the order the modules declare them.
  void add_acceleration(Species s, Field f) { accelerations_[index(s)].push_back(f); }
  void add_kicked_scalar(Species s, KickedScalar k) { kicked_[index(s)].push_back(k); }

  void set_now(Tick now) { now_ = now; }
  Tick now() const { return now_; }
  double time() const { return timeline_.time(now_); }
  const Timeline& timeline() const { return timeline_; }

  // The tick at which particle i's step ends.
  static Tick step_end(const ParticleStore& store, std::size_t i) {
    return store.integer(Field::step_begin)[i] + step_length(store.integer(Field::time_bin)[i]);
  }
  // Whether particle i's step ends now.
  bool active(const ParticleStore& store, std::size_t i) const {
    return step_end(store, i) == now_;
  }
  // The middle of its step, where its velocity (after kick1) belongs.
  double step_middle_time(const ParticleStore& store, std::size_t i) const {
    const Tick begin = store.integer(Field::step_begin)[i];
    const double t0 = timeline_.time(begin);
    return t0 + 0.5 * (timeline_.time(begin + step_length(store.integer(Field::time_bin)[i])) - t0);
  }
  // The time from there to now, over which its velocity and kicked scalars are predicted.
  double prediction_interval(const ParticleStore& store, std::size_t i) const {
    return time() - step_middle_time(store, i);
  }
  // The same, zero for particles whose step ends now (they were just kicked to now).
  double lag(const ParticleStore& store, std::size_t i) const {
    return active(store, i) ? 0.0 : prediction_interval(store, i);
  }

  std::array<double, 3> acceleration(const ParticleStore& store, std::size_t i) const {
    const double* g = &store.real(Field::acceleration)[3 * i];
    std::array<double, 3> a = {g[0], g[1], g[2]};
    for (const Field f : accelerations_[index(store.species())]) {
      const double* m = &store.real(f)[3 * i];
      for (int k = 0; k < 3; ++k) a[k] += m[k];
    }
    return a;
  }
  // Kicks velocity and kicked scalars of particle i over dt.
  void kick(ParticleStore& store, std::size_t i, double dt) const {
    const std::array<double, 3> a = acceleration(store, i);
    physics::kick(&store.real(Field::velocities)[3 * i], a.data(), dt);
    for (const KickedScalar& k : kicked_[index(store.species())]) {
      double& value = store.real(k.value)[i];
      const double change = store.real(k.rate)[i] * dt;
      value = !k.at_most_halved || change > -0.5 * value ? value + change : 0.5 * value;
    }
  }
  // The closing half kick (kick2) of a particle whose step ends now: from the middle of its
  // step to now; the opening half kick (kick1) of one whose step starts now: to its middle.
  void closing_kick(ParticleStore& store, std::size_t i) const {
    kick(store, i, prediction_interval(store, i));
  }
  void opening_kick(ParticleStore& store, std::size_t i) const {
    kick(store, i, step_middle_time(store, i) - time());
  }
  // The time positions drift over from tick `from` to now.
  double drift_interval(Tick from) const { return timeline_.time(now_) - timeline_.time(from); }

 private:
  static std::size_t index(Species s) { return static_cast<std::size_t>(s); }
  const Timeline& timeline_;
  Tick now_ = 0;
  std::array<std::vector<Field>, kNumSpecies> accelerations_;
  std::array<std::vector<KickedScalar>, kNumSpecies> kicked_;
};

}  // namespace stardag
