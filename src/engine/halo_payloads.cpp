// The halo messages: what each exchange phase carries of a particle, packed into and
// unpacked from one buffer per peer and phase, and the message nodes that send them.
#include <mpi.h>

#include <algorithm>

#include "simulation_detail.hpp"
#include "stardag/error.hpp"
#include "stardag/halo.hpp"
#include "stardag/physics/gravity/timestep.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/simulation.hpp"
#include "stardag/tasks/step_graph.hpp"

namespace stardag {

Simulation::Peer& Simulation::peer_of(int rank) {
  for (Peer& peer : peers_)
    if (peer.rank == rank) return peer;
  fail("internal: no halo exchange with rank {}", rank);
}

// Values per particle of each phase: positions (coordinates, mass; gas under SPH also the
// predicted velocity, bin and step start), densities (rho, h, grad-h factor,
// div v, |curl v|, predicted entropy), bins (bin, step start, tick of the last wake-up).
std::size_t Simulation::payload_size(int phase,
                                     const std::array<std::size_t, kNumSpecies>& counts) const {
  std::size_t values = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    const bool sph = hydro_ && s == Species::gas;
    const std::size_t per = phase == 0 ? (sph ? 9 : 4) : (sph ? (phase == 1 ? 6 : 3) : 0);
    values += per * counts[k];
  }
  return values;
}

void Simulation::pack(Peer& peer, int phase) {
  double* out = peer.outbox[phase].data();
  HydroSolver* hydro = hydro_;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    const bool sph = hydro && s == Species::gas;
    if (phase > 0 && !sph) continue;
    const ParticleStore& store = state_.particles[s];
    if (s == Species::dark_matter && !peer.pseudo.empty()) {  // positions only
      for (const std::int64_t what : peer.dark_matter_order) {
        std::array<double, 3> x;
        double m;
        if (what >= 0) {
          const auto i = static_cast<std::size_t>(what);
          x = {store.real(Field::coordinates)[3 * i], store.real(Field::coordinates)[3 * i + 1],
               store.real(Field::coordinates)[3 * i + 2]};
          m = store.real(Field::masses)[i];
        } else {
          const PseudoParticle& p = peer.pseudo[static_cast<std::size_t>(-1 - what)];
          centre_of_mass(state_.particles, keys_, p.keys, periodic_box_, x, m);
        }
        for (int q = 0; q < 3; ++q) *out++ = x[q];
        *out++ = m;
      }
      continue;
    }
    for (const std::size_t i : peer.send_particles[k]) {
      {
        if (phase == 0) {
          for (int q = 0; q < 3; ++q) *out++ = store.real(Field::coordinates)[3 * i + q];
          *out++ = store.real(Field::masses)[i];
          if (!sph) continue;
          for (int q = 0; q < 3; ++q) *out++ = hydro->predicted_velocities()[3 * i + q];
          *out++ = std::bit_cast<double>(store.integer(Field::time_bin)[i]);
          *out++ = std::bit_cast<double>(store.integer(Field::step_begin)[i]);
        } else if (phase == 1) {
          *out++ = store.real(Field::density)[i];
          *out++ = store.real(Field::smoothing_length)[i];
          *out++ = store.real(Field::grad_h_factor)[i];
          *out++ = store.real(Field::velocity_divergence)[i];
          *out++ = store.real(Field::velocity_curl)[i];
          *out++ = hydro->predicted_entropies()[i];
        } else {
          *out++ = std::bit_cast<double>(store.integer(Field::time_bin)[i]);
          *out++ = std::bit_cast<double>(store.integer(Field::step_begin)[i]);
          *out++ = std::bit_cast<double>(store.integer(Field::woken_at)[i]);
        }
      }
    }
  }
  if (out != peer.outbox[phase].data() + peer.outbox[phase].size())
    fail("internal: halo message {} to rank {} packed {} values for {}", phase, peer.rank,
         out - peer.outbox[phase].data(), peer.outbox[phase].size());
}

std::uint64_t Simulation::unpack(Peer& peer, int phase) {
  const double* in = peer.inbox[phase].data();
  HydroSolver* hydro = hydro_;
  std::uint64_t n = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    const bool sph = hydro && s == Species::gas;
    if (phase > 0 && !sph) continue;
    ParticleStore& store = state_.particles[s];
    for (int c : peer.receive_cells) {
      const Cell& cell = cells_.cells[cells_.top_level[c]];
      for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i, ++n) {
        if (phase == 0) {
          for (int q = 0; q < 3; ++q) store.real(Field::coordinates)[3 * i + q] = *in++;
          store.real(Field::masses)[i] = *in++;
          if (!sph) continue;
          for (int q = 0; q < 3; ++q) hydro->predicted_velocities()[3 * i + q] = *in++;
          store.integer(Field::time_bin)[i] = std::bit_cast<std::int64_t>(*in++);
          store.integer(Field::step_begin)[i] = std::bit_cast<std::int64_t>(*in++);
        } else if (phase == 1) {
          store.real(Field::density)[i] = *in++;
          store.real(Field::smoothing_length)[i] = *in++;
          store.real(Field::grad_h_factor)[i] = *in++;
          store.real(Field::velocity_divergence)[i] = *in++;
          store.real(Field::velocity_curl)[i] = *in++;
          hydro->predicted_entropies()[i] = *in++;
        } else {
          store.integer(Field::time_bin)[i] = std::bit_cast<std::int64_t>(*in++);
          store.integer(Field::step_begin)[i] = std::bit_cast<std::int64_t>(*in++);
          store.integer(Field::woken_at)[i] = std::bit_cast<std::int64_t>(*in++);
        }
      }
      if (!sph) continue;
      if (phase == 0)
        hydro->import_cell(c, store);
      else if (phase == 1)
        hydro->import_densities(c, store);
      else
        hydro->note_bins(c, store);
    }
  }
  return n;
}

tasks::TaskGraph::Start Simulation::make_message(tasks::TaskKind kind, int rank) {
  // The phase by the kind's name: send_/receive_ positions, densities or bins.
  const std::string& name = kinds_.info(kind).name;
  const bool send = name.starts_with("send_");
  const std::string_view what = std::string_view(name).substr(name.find('_') + 1);
  const int phase = what == "positions" ? 0 : what == "densities" ? 1 : 2;
  constexpr int kTag = 7100;  // + phase
  return [this, rank, phase, send](std::function<void()> done) {
    Peer& peer = peer_of(rank);
    if (send) {
      pack(peer, phase);
      messages_->send(rank, kTag + phase, peer.outbox[phase].data(),
                      peer.outbox[phase].size() * sizeof(double), std::move(done));
      return static_cast<std::uint64_t>(peer.outbox[phase].size());
    }
    messages_->receive(rank, kTag + phase, peer.inbox[phase].data(),
                       peer.inbox[phase].size() * sizeof(double), std::move(done));
    return static_cast<std::uint64_t>(peer.inbox[phase].size());
  };
}

}  // namespace stardag
