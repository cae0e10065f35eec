#pragma once
// SPH of the step's graph (Springel & Hernquist 2002; Springel 2005): per top-level cell, the
// gas predictions of the drift, a density task (one density loop of the active gas at the
// predicted h), a ghost task (the smoothing-length iteration of what density left
// unconverged), a force task (equation of motion and entropy rates of the active gas; the
// pressures and sound speeds it reads are made per chunk on first use) and a limiter task
// (the time-bin limiter). Each task
// writes only its own cell's particles; neighbours are found among the cells whose gas boxes
// come within reach, so results are the same for any number of threads.
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "stardag/cells.hpp"
#include "stardag/config.hpp"
#include "stardag/error.hpp"
#include "stardag/physics/hydro/density.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/hydro/force.hpp"
#include "stardag/physics/hydro/neighbours.hpp"
#include "stardag/physics/hydro/smoothing_length.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

// Neighbour work of one cell in the last step, written by its own tasks.
struct HydroCellWork {
  std::uint64_t density_evaluations = 0;  // density loops of single particles
  std::uint64_t density_pairs = 0;        // neighbours summed over in the accepted loops
  std::uint64_t force_pairs = 0;
  std::uint64_t iterations_in_ghost = 0;  // density loops the ghost needed
};

class HydroSolver {
 public:
  // Reads hydro.*; `periodic_box` is zero for open boundaries.
  HydroSolver(const Config& config, const std::array<double, 3>& periodic_box);

  double gamma() const { return gamma_; }
  // The Courant step of an active gas particle after its force computation.
  double courant_step(const ParticleStore& gas, std::size_t i) const;

  // After a rebuild: storage for the new cells and gas order. `tick_length` is the
  // timeline's tick (the drift turns sleepers' bins into step lengths with it); `local` says
  // which cells are this rank's, empty on one rank (the others hold copies, whose force loops
  // run elsewhere, so their signals reach the limiter by its own loop).
  void reset(const CellTree& cells, std::size_t gas_count, double tick_length,
             const std::vector<char>& local = {});
  // Before each step's graph runs (to tick `now`): the boxes of the cell tree and the force
  // inputs are to be made anew.
  void begin_step(Tick now);

  // Task bodies; `active(i)` says whether gas particle i's step ends now, `lag(i)` is the
  // time from the middle of its step to now (what velocities and entropies are predicted
  // over).
  template <typename Lag, typename Active>
  void predict_cell(int cell, ParticleStore& gas, double drift_dt, Lag&& lag, Active&& active);
  template <typename Active>
  std::uint64_t density_cell(int cell, ParticleStore& gas, Active&& active);
  // `initial`: the ICs' internal energies become entropies (the first step).
  std::uint64_t ghost_cell(int cell, ParticleStore& gas, bool initial);
  template <typename Active>
  std::uint64_t force_cell(int cell, ParticleStore& gas, Active&& active);
  // After time_step: which gas of the cell changed its bin since the limiters last ran (its
  // step renewed now, or the last step's limiter shortened it), and per chunk whether any did
  // and their smallest bin, which the limiters nearby read.
  void note_bins(int cell, const ParticleStore& gas);
  // Computes, for the cell's gas, the bin the limiter imposes (see wake_bin).
  std::uint64_t limiter_cell(int cell, const ParticleStore& gas, const Timeline& timeline);
  // The bin the limiter imposes on gas particle i this step, or -1 for none.
  int wake_bin(std::size_t i) const { return wake_bins_[i]; }

  const HydroCellWork& work(int cell) const { return work_[cell]; }

  // Distributed runs. A cell holding copies of another rank's gas gets its data from messages:
  // positions, predicted velocities and entropies and bins (then import_cell makes its chunks,
  // boxes and start bins), final densities (then import_densities its reach), new bins and
  // the tick of their last wake-up (then note_bins).
  void import_cell(int cell, const ParticleStore& gas);
  void import_densities(int cell, const ParticleStore& gas);
  std::span<double> predicted_velocities() { return predicted_velocities_; }
  std::span<double> predicted_entropies() { return predicted_entropies_; }
  double h_max(int cell) const { return cell_state_[cell].h_max; }

  // u = A rho^(gamma-1) / (gamma-1) of gas particle i, remembered with its (A, rho): gas whose
  // entropy and density did not change since the last call (most of a sleeping medium) costs
  // no pow. Only the task of i's cell may call it.
  double internal_energy(std::size_t i, double entropy, double density) {
    Memo& m = energy_memo_[i];
    if (m.entropy != entropy || m.density != density) {
      m = {entropy, density,
           physics::hydro::internal_energy_from_entropy(entropy, density, gamma_)};
    }
    return m.energy;
  }

 private:
  struct Pending {  // a particle whose h the density task did not settle
    std::size_t index;
    physics::hydro::SmoothingLengthState state;
  };
  struct CellState {
    bool has_gas = false;
    std::array<double, 3> centre{};  // box around the gas at its drifted positions
    std::array<double, 3> half_width{};
    double h_max = 0.0;            // largest h of the cell's gas (after ghost)
    std::uint64_t active_gas = 0;  // active gas this step (from density)
    // The gas in chunks of kChunk consecutive (Peano-Hilbert-ordered, so compact) particles,
    // each with its box and largest h: the units the SPH loops test against a target's reach.
    std::vector<physics::hydro::CandidateCell> chunks;
    std::vector<Pending> pending;  // density -> ghost
  };
  static constexpr std::size_t kChunk = 16;

  // The boxes (after the drifts) and largest h (after the ghosts) of every node of the cell
  // tree, bottom-up, made once per step by whichever task needs them first.
  struct NodeBox {
    std::array<double, 3> lo{}, hi{};
    std::array<double, 3> centre{}, half_width{};
    double h_max = 0.0;
    bool has_gas = false;
    bool changed = false;  // some chunk below renewed or woke a bin this step (after time_step)
  };
  // The cell's chunks and their boxes (and the cell's), calling each(i) on every gas particle
  // in the same pass.
  template <typename Each>
  void box_chunks(int cell, const ParticleStore& gas, Each&& each);
  // Packs the particles of `near` that the active targets of `chunk` can reach, tested
  // against the box of those targets (PackedCandidates). Even for one target this beats
  // testing the boxes of `near` per target (Sedov 64^3: 21 s against 26 s; Sod n = 96 lattice
  // 16 s against 21 s), since the packed test vectorises and the packed list is tight.
  template <typename Active>
  void pack(const physics::hydro::CandidateCell& chunk, Active&& active, double radius,
            bool with_reach, const physics::hydro::CandidateList& near, const ParticleStore& gas,
            physics::hydro::PackedCandidates& out) const;
  void ensure_boxes();
  void ensure_reach();
  // The largest h of each chunk of the cell and of the cell.
  static void set_reach(CellState& state, std::span<const double> h);
  void ensure_changed();

  physics::hydro::IndexRange gas_range(int cell) const;
  std::size_t chunk_count(int cell) const { return (gas_range(cell).size() + kChunk - 1) / kChunk; }
  // The global number of the chunk of the cell that holds gas particle i.
  int chunk_of(int cell, std::size_t i) const {
    return first_chunk_[cell] + static_cast<int>((i - gas_range(cell).begin) / kChunk);
  }
  // The chunks of the cells with gas that come within max(radius, their h_max if
  // `with_reach`) of the box of `cell`: the candidates of the SPH loops (their global chunk
  // numbers in `chunk_ids`; with `only_changed`, only chunks whose bins changed this step).
  void gather(int cell, double radius, bool with_reach, physics::hydro::CandidateList& out,
              std::vector<int>* chunk_ids = nullptr, bool only_changed = false) const;
  // The same around the box of some of its particles (centre, half widths).
  void gather_around(const std::array<double, 3>& centre, const std::array<double, 3>& half_width,
                     double radius, bool with_reach, physics::hydro::CandidateList& out,
                     std::vector<int>* chunk_ids = nullptr, bool only_changed = false) const;
  // The box of the particles `active` picks in `range` (a cell's or a chunk's: a cell's active
  // particles are often a corner of it, with fewer candidates than the whole cell).
  template <typename Active>
  static void active_box(physics::hydro::IndexRange range, std::span<const double> positions,
                         Active&& active, std::array<double, 3>& centre,
                         std::array<double, 3>& half_width);
  // The pressures, sound speeds and Balsara factors of a chunk (global chunk number), made
  // by whichever force task first needs them this step: a pure function of the chunk's final
  // densities and predicted entropies, so the result is the same whoever computes it, and
  // only chunks near active gas pay for it.
  void ensure_force_inputs(int chunk, const ParticleStore& gas);
  // Those of `from` within reach of the box of `target` (a chunk of targets).
  void filter(const physics::hydro::CandidateCell& target, double radius, bool with_reach,
              const physics::hydro::CandidateList& from, physics::hydro::CandidateList& out) const;
  physics::hydro::DensityParticles density_particles(const ParticleStore& gas) const;
  void store_density(ParticleStore& gas, std::size_t i, double h,
                     const physics::hydro::DensitySums& sums) const;
  [[noreturn]] void fail_unconverged(const ParticleStore& gas, std::size_t i,
                                     const physics::hydro::SmoothingLengthState& state,
                                     const physics::hydro::DensitySums& sums) const;

  double gamma_;
  double courant_;
  bool balsara_switch_;     // hydro.balsara; off: the viscosity acts at full strength everywhere
  int max_bin_difference_;  // hydro.max_bin_difference: the limiter's largest neighbour bin gap
  bool signal_wake_ups_;    // hydro.signal_wake_up: wake sleeping gas on the Courant condition too
  physics::hydro::SmoothingLengthParams smoothing_;
  physics::hydro::ForceParams force_params_;
  std::array<double, 3> box_;
  double max_h_;  // half the shortest periodic side (one image per neighbour)
  double tick_length_ = 0.0;

  const CellTree* cells_ = nullptr;
  std::vector<CellState> cell_state_;
  std::vector<int> leaf_of_node_;  // top-level cell of a tree node, -1 for inner nodes
  std::vector<int> first_chunk_;   // per cell: the global number of its first chunk
  std::vector<physics::hydro::IndexRange> chunk_ranges_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> chunk_claimed_, chunk_ready_;  // step epochs
  std::uint64_t epoch_ = 0;
  Tick now_ = 0;
  Tick previous_now_ = std::numeric_limits<Tick>::min();  // the last step's tick, if any
  // Per chunk, after time_step: whether a bin in it changed (see note_bins), and the smallest
  // changed bin.
  std::vector<std::uint8_t> chunk_changed_;
  std::vector<std::int64_t> chunk_min_bin_;
  std::vector<NodeBox> nodes_;
  std::atomic<bool> boxes_ready_{false}, reach_ready_{false}, changed_ready_{false};
  std::mutex nodes_mutex_;
  std::vector<HydroCellWork> work_;
  // Per gas particle, recomputed every step.
  std::vector<double> predicted_velocities_;  // interleaved xyz
  std::vector<double> predicted_entropies_;
  std::vector<double> pressure_terms_, sound_speeds_, balsara_;
  std::vector<int> wake_bins_;
  // After time_step: the bin of gas whose bin changed (see note_bins), kNoNeighbourBin for the
  // rest; what the limiters compare with.
  std::vector<std::int64_t> changed_bins_;
  // Per gas particle, the pair signal velocity that would wake it (set by the drift; infinite
  // for active gas), and the largest above it an active neighbour's force loop measured
  // (read and cleared by its limiter).
  std::vector<double> sleeper_thresholds_;
  std::vector<double> sleeper_signals_;
  std::vector<std::uint8_t> foreign_chunk_;  // chunks of cells holding other ranks' gas
  struct Memo {
    double entropy = std::numeric_limits<double>::quiet_NaN();  // NaN: never equal, so unset
    double density = std::numeric_limits<double>::quiet_NaN();
    double energy = 0.0;
  };
  std::vector<Memo> energy_memo_;
  // Bins as at the start of the step (copied by drift; none for a particle without a step),
  // which the force loop reads while time_step renews them, and its smallest neighbour bin.
  std::vector<physics::hydro::TimeBin> start_bins_, force_min_bins_;
};

template <typename Each>
void HydroSolver::box_chunks(int cell, const ParticleStore& gas, Each&& each) {
  const physics::hydro::IndexRange range = gas_range(cell);
  CellState& state = cell_state_[cell];
  state.has_gas = range.size() > 0;
  state.chunks.clear();
  if (!state.has_gas) return;
  const auto pos = gas.real(Field::coordinates);
  constexpr double kHuge = std::numeric_limits<double>::max();
  std::array<double, 3> cell_lo{kHuge, kHuge, kHuge}, cell_hi{-kHuge, -kHuge, -kHuge};
  for (std::size_t first = range.begin; first < range.end; first += kChunk) {
    const std::size_t last = std::min(first + kChunk, range.end);
    std::array<double, 3> lo{kHuge, kHuge, kHuge}, hi{-kHuge, -kHuge, -kHuge};
    for (std::size_t i = first; i < last; ++i) {
      each(i);
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], pos[3 * i + k]);
        hi[k] = std::max(hi[k], pos[3 * i + k]);
      }
    }
    physics::hydro::CandidateCell chunk;
    chunk.range = {first, last};
    for (int k = 0; k < 3; ++k) {
      chunk.centre[k] = 0.5 * (lo[k] + hi[k]);
      chunk.half_width[k] = 0.5 * (hi[k] - lo[k]);
      cell_lo[k] = std::min(cell_lo[k], lo[k]);
      cell_hi[k] = std::max(cell_hi[k], hi[k]);
    }
    state.chunks.push_back(chunk);
  }
  for (int k = 0; k < 3; ++k) {
    state.centre[k] = 0.5 * (cell_lo[k] + cell_hi[k]);
    state.half_width[k] = 0.5 * (cell_hi[k] - cell_lo[k]);
  }
}

template <typename Active>
void HydroSolver::active_box(physics::hydro::IndexRange range, std::span<const double> positions,
                             Active&& active, std::array<double, 3>& centre,
                             std::array<double, 3>& half_width) {
  constexpr double kHuge = std::numeric_limits<double>::max();
  std::array<double, 3> lo{kHuge, kHuge, kHuge}, hi{-kHuge, -kHuge, -kHuge};
  for (std::size_t i = range.begin; i < range.end; ++i) {
    if (!active(i)) continue;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], positions[3 * i + k]);
      hi[k] = std::max(hi[k], positions[3 * i + k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (lo[k] + hi[k]);
    half_width[k] = 0.5 * (hi[k] - lo[k]);
  }
}

template <typename Active>
void HydroSolver::pack(const physics::hydro::CandidateCell& chunk, Active&& active, double radius,
                       bool with_reach, const physics::hydro::CandidateList& near,
                       const ParticleStore& gas, physics::hydro::PackedCandidates& out) const {
  const auto pos = gas.real(Field::coordinates);
  std::array<double, 3> centre{}, half_width{};
  active_box(chunk.range, pos, active, centre, half_width);
  out.pack(near, centre, half_width, radius, with_reach, pos,
           with_reach ? gas.real(Field::smoothing_length) : std::span<const double>{},
           physics::hydro::MinimumImage(box_));
}

template <typename Lag, typename Active>
void HydroSolver::predict_cell(int cell, ParticleStore& gas, double drift_dt, Lag&& lag,
                               Active&& active) {
  const auto vel = gas.real(Field::velocities);
  const auto grav = gas.real(Field::acceleration);
  const auto hydro = gas.real(Field::hydro_acceleration);
  const auto entropy = gas.real(Field::entropy);
  const auto entropy_rate = gas.real(Field::entropy_rate);
  // div v as the last force loop measured it, with the final densities as the volumes
  // (m_j / rho_j, as SWIFT's Gadget-2 scheme predicts h): on the Sedov blast the total energy
  // drifts by 2.7e-3 instead of 4.3e-3 (64^3) with it than with the density loop's div v.
  const auto div_v = gas.real(Field::predicted_divergence);
  const auto bins = gas.integer(Field::time_bin);
  auto rho = gas.real(Field::density);
  auto h = gas.real(Field::smoothing_length);
  box_chunks(cell, gas, [&](std::size_t i) {
    const double dt = lag(i);
    for (int k = 0; k < 3; ++k)
      predicted_velocities_[3 * i + k] = vel[3 * i + k] + (grav[3 * i + k] + hydro[3 * i + k]) * dt;
    predicted_entropies_[i] = entropy[i] + entropy_rate[i] * dt;
    start_bins_[i] = bins[i] < 0 ? physics::hydro::kNoNeighbourBin
                                 : static_cast<physics::hydro::TimeBin>(bins[i]);
    if (drift_dt != 0.0 && div_v[i] != 0.0) {  // Gadget-2's prediction, first order in div v dt
      rho[i] = physics::hydro::predict_density(rho[i], div_v[i], drift_dt);
      h[i] = physics::hydro::predict_smoothing_length(h[i], div_v[i], drift_dt);
    }
    // Above this pair signal velocity the Courant step 2 C h / v_sig is shorter than the
    // sleeper's step (a relative margin far above rounding: never too high).
    if (signal_wake_ups_)
      sleeper_thresholds_[i] =
          active(i) || bins[i] < 0
              ? std::numeric_limits<double>::infinity()
              : (1.0 - 1e-9) * 2.0 * courant_ * h[i] /
                    (static_cast<double>(Timeline::step_ticks(static_cast<int>(bins[i]))) *
                     tick_length_);
  });
}

template <typename Active>
std::uint64_t HydroSolver::density_cell(int cell, ParticleStore& gas, Active&& active) {
  CellState& state = cell_state_[cell];
  state.pending.clear();
  state.active_gas = 0;
  work_[cell] = HydroCellWork{};
  const physics::hydro::IndexRange range = gas_range(cell);
  const auto h = gas.real(Field::smoothing_length);
  const auto mass = gas.real(Field::masses);
  double radius = 0.0;
  for (std::size_t i = range.begin; i < range.end; ++i)
    if (active(i)) {
      ++state.active_gas;
      radius = std::max(radius, physics::hydro::kNeighbourCacheReach * h[i]);
    }
  if (state.active_gas == 0) return 0;
  ensure_boxes();
  physics::hydro::CandidateList near;
  physics::hydro::PackedCandidates candidates;
  physics::hydro::NeighbourCache cache;
  std::array<double, 3> centre, half_width;
  active_box(range, gas.real(Field::coordinates), active, centre, half_width);
  gather_around(centre, half_width, radius, false, near);
  const physics::hydro::DensityParticles particles = density_particles(gas);
  for (const physics::hydro::CandidateCell& chunk : state.chunks) {
    double chunk_radius = 0.0;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i)
      if (active(i)) chunk_radius = std::max(chunk_radius, h[i]);
    if (chunk_radius == 0.0) continue;
    // Reaching a little beyond h, so that the neighbour cache serves small Newton steps up.
    pack(chunk, active, physics::hydro::kNeighbourCacheReach * chunk_radius, false, near, gas,
         candidates);
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i) {
      if (!active(i)) continue;
      physics::hydro::SmoothingLengthState iteration(h[i]);
      if (!(iteration.h > 0.0) || !std::isfinite(iteration.h))
        fail("gas particle {}: smoothing length {} is not a positive number", gas.ids()[i],
             iteration.h);
      // One loop over the candidates; the Newton steps within the neighbours it found (h
      // shrinking, or growing by under 1%) are summed from them, bitwise what the ghost's
      // fresh loops would give; the rest is left to the ghost.
      physics::hydro::DensitySums sums;
      double h_tried = 0.0;
      bool converged = false, fresh = true;
      do {
        h_tried = iteration.h;
        sums = fresh ? physics::hydro::density_sums(particles, i, h_tried, candidates, box_, &cache)
                     : physics::hydro::density_sums(particles, i, h_tried, cache, box_);
        fresh = false;
        ++work_[cell].density_evaluations;
        converged = physics::hydro::update_smoothing_length(
                        iteration, sums, mass[i] * smoothing_.neighbours, smoothing_.tolerance)
                        .converged;
      } while (!converged && iteration.h <= cache.radius() &&
               iteration.iterations < smoothing_.max_iterations);
      if (converged) {
        store_density(gas, i, h_tried, sums);
        work_[cell].density_pairs += static_cast<std::uint64_t>(sums.neighbours);
      } else {
        state.pending.push_back({i, iteration});
      }
    }
  }
  return state.active_gas;
}

template <typename Active>
std::uint64_t HydroSolver::force_cell(int cell, ParticleStore& gas, Active&& active) {
  const CellState& state = cell_state_[cell];
  if (state.active_gas == 0) return 0;
  const physics::hydro::IndexRange range = gas_range(cell);
  const auto h = gas.real(Field::smoothing_length);
  double radius = 0.0;
  for (std::size_t i = range.begin; i < range.end; ++i)
    if (active(i)) radius = std::max(radius, h[i]);
  ensure_reach();
  physics::hydro::CandidateList near;
  physics::hydro::PackedCandidates candidates;
  std::vector<int> chunk_ids;
  std::array<double, 3> centre, half_width;
  active_box(range, gas.real(Field::coordinates), active, centre, half_width);
  gather_around(centre, half_width, radius, true, near, &chunk_ids);
  for (const int chunk : chunk_ids) ensure_force_inputs(chunk, gas);
  // Sleeping neighbours learn the signal velocities of their pairs (see limiter_cell).
  const physics::hydro::SleeperSignals sleepers{sleeper_thresholds_, sleeper_signals_};
  const physics::hydro::SleeperSignals* record = signal_wake_ups_ ? &sleepers : nullptr;
  const physics::hydro::ForceParticles particles{gas.real(Field::coordinates),
                                                 predicted_velocities_,
                                                 gas.real(Field::masses),
                                                 h,
                                                 gas.real(Field::density),
                                                 pressure_terms_,
                                                 sound_speeds_,
                                                 balsara_,
                                                 start_bins_};
  auto acceleration = gas.real(Field::hydro_acceleration);
  auto entropy_rate = gas.real(Field::entropy_rate);
  auto signal_velocity = gas.real(Field::max_signal_velocity);
  auto prediction_divergence = gas.real(Field::predicted_divergence);
  std::uint64_t pairs = 0, targets = 0;
  for (const physics::hydro::CandidateCell& chunk : state.chunks) {
    double chunk_radius = 0.0;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i)
      if (active(i)) chunk_radius = std::max(chunk_radius, h[i]);
    if (chunk_radius == 0.0) continue;
    pack(chunk, active, chunk_radius, true, near, gas, candidates);
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i) {
      if (!active(i)) continue;
      const physics::hydro::HydroForce f =
          physics::hydro::hydro_force(particles, i, candidates, box_, force_params_, record);
      for (int k = 0; k < 3; ++k) acceleration[3 * i + k] = f.acceleration[k];
      entropy_rate[i] = f.entropy_rate;
      signal_velocity[i] = f.max_signal_velocity;
      force_min_bins_[i] = static_cast<physics::hydro::TimeBin>(f.min_neighbour_bin);
      prediction_divergence[i] = f.divergence;
      pairs += static_cast<std::uint64_t>(f.neighbours);
      ++targets;
    }
  }
  work_[cell].force_pairs = pairs;
  return targets;
}

}  // namespace stardag
