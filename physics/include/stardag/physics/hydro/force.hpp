#pragma once
// The SPH force loop: Gadget-2's entropy-conserving equation of motion with grad-h terms
// (Springel & Hernquist 2002; Springel 2005, eqs. 7-10), the viscous entropy source
// and the signal velocity for the Courant step, for target particles only. Each pair is seen
// from both sides (no scatter writes to j, so a task writes only its own cell) with formulas
// that give bitwise equal pair terms from either side, so momentum is conserved to rounding.
//
//  dv_i/dt = -sum_j m_j [ f_i P_i/rho_i^2 grad_i W_ij(h_i) + f_j P_j/rho_j^2 grad_i W_ij(h_j)
//                         + Pi_ij grad_i Wbar_ij ],        Wbar_ij = (W(h_i) + W(h_j)) / 2
//  dA_i/dt = (gamma - 1) / (2 rho_i^(gamma-1)) sum_j m_j Pi_ij v_ij . grad_i Wbar_ij
//
// Neighbours are all j with 0 < r_ij < max(h_i, h_j) (gather and scatter), so the candidates
// of a target cell must be every cell within max(h_max of the target cell, h_max of that
// cell) of it, not only those within the target's own h.
#include <array>
#include <cstddef>
#include <span>

#include "stardag/physics/hydro/neighbours.hpp"
#include "stardag/physics/hydro/timestep.hpp"

namespace stardag::physics::hydro {

// Read-only inputs, indexed like the particle arrays. Inactive particles enter with their
// predicted (drifted) values: positions, velocities, and pressure terms and sound speeds from
// predicted entropies and densities (prepare_force_inputs after the drift).
struct ForceParticles {
  std::span<const double> positions;   // interleaved xyz, inside [0, box) if periodic
  std::span<const double> velocities;  // predicted, interleaved xyz
  std::span<const double> masses;
  std::span<const double> smoothing_lengths;  // support radii h
  std::span<const double> densities;
  std::span<const double> pressure_terms;  // f_i P_i / rho_i^2 (grad-h factor included)
  std::span<const double> sound_speeds;
  std::span<const double> balsara;     // Balsara factors of viscosity.hpp
  std::span<const TimeBin> time_bins;  // for the limiter; may be empty
};

struct ForceParams {
  double alpha = 0.8;        // hydro.viscosity_alpha
  double gamma = 5.0 / 3.0;  // hydro.gamma
};

// What one target gets from its neighbours.
struct HydroForce {
  std::array<double, 3> acceleration{};     // hydrodynamical part of dv/dt
  double entropy_rate = 0.0;                // dA/dt
  double max_signal_velocity = 0.0;         // max_j v_sig,ij, at least 2 c_i
  int min_neighbour_bin = kNoNeighbourBin;  // smallest bin among neighbours (kNoNeighbourBin
                                            // if none or no time_bins given)
  double neighbours = 0.0;                  // pairs counted (r_ij < max(h_i, h_j), j != i)
  double divergence = 0.0;  // -sum_j (m_j / rho_j) v_ij . grad_i W(h_i): div v at final rho
};

// What the force loop of an active particle i tells its sleeping neighbours: for each j whose
// threshold[j] v_sig,ij exceeds, largest[j] is raised (atomically) to v_sig,ij if that is
// larger. Sleeping gas ahead of a shock learns this way, from the pairs the force loops
// compute anyway, the Courant step it would need now (the signal wake-up of limiter.hpp); the
// threshold, infinite for active gas, is the signal its present step already allows, so that
// most pairs cost no atomic operation. Only a maximum is taken, so the result does not depend
// on the order the tasks run in. Needs time_bins in the ForceParticles.
struct SleeperSignals {
  std::span<const double> threshold;
  std::span<double> largest;
};

// The force on particle i (its densities, pressure terms... must be final) from the
// candidate ranges, which must include every j within max(h_i, h_j) of i. With
// CandidateCells, cells farther from i than max(h_i, cell.h_max) are skipped.
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                       const ForceParams& params);
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       const CandidateList& candidates, const std::array<double, 3>& box,
                       const ForceParams& params, const SleeperSignals* sleepers = nullptr);
// The same over a packed list (PackedCandidates::pack with the reach of i's group).
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       const PackedCandidates& candidates, const std::array<double, 3>& box,
                       const ForceParams& params, const SleeperSignals* sleepers = nullptr);
// The same, building the list (for tests and occasional callers).
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                       const ForceParams& params);

// Where hydro_forces writes for the targets (overwriting; gravity is added elsewhere).
struct ForceResults {
  std::span<double> accelerations;  // interleaved xyz
  std::span<double> entropy_rates;
  std::span<double> max_signal_velocities;
  std::span<TimeBin> min_neighbour_bins;  // may be empty
};

// hydro_force for the targets [targets), all with the same candidate ranges (a cell's).
void hydro_forces(const ForceParticles& particles, IndexRange targets,
                  std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out);
void hydro_forces(const ForceParticles& particles, IndexRange targets,
                  std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out);
// The same for a list of target indices (e.g. the active particles of a cell).
void hydro_forces(const ForceParticles& particles, std::span<const std::size_t> targets,
                  std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out);
void hydro_forces(const ForceParticles& particles, std::span<const std::size_t> targets,
                  std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out);

// Per-particle inputs of the force loop for particles [range), from the density loop's
// results (or their predictions for inactive particles): P = A rho^gamma,
// pressure term f P / rho^2, c = sqrt(gamma P / rho) and the Balsara factor.
struct ForceInputs {
  std::span<double> pressures;  // may be empty
  std::span<double> pressure_terms;
  std::span<double> sound_speeds;
  std::span<double> balsara;
};
void prepare_force_inputs(IndexRange range, std::span<const double> entropies,
                          std::span<const double> densities,
                          std::span<const double> smoothing_lengths,
                          std::span<const double> grad_h_factors,
                          std::span<const double> velocity_divergences,
                          std::span<const double> velocity_curls, double gamma,
                          const ForceInputs& out);

}  // namespace stardag::physics::hydro
