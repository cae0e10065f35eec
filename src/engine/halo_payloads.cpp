// The halo messages: what each exchange phase carries of a particle, packed into and
// unpacked from one buffer per peer and phase, and the message nodes that send them.
#include <algorithm>
#include <bit>

#include "stardag/error.hpp"
#include "stardag/halo.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

Simulation::Peer& Simulation::peer_of(int rank) {
  for (Peer& peer : peers_)
    if (peer.rank == rank) return peer;
  fail("internal: no halo exchange with rank {}", rank);
}

int Simulation::halo_phase(std::string_view name) const {
  for (std::size_t p = 0; p < halo_phases_.size(); ++p)
    if (halo_phases_[p] == name) return static_cast<int>(p);
  fail("internal: no halo exchange named {}", name);
}

// What exchange `phase` carries of species s, per particle in order: for the positions the
// coordinates and masses, then every module's columns (halo_columns), in registration order.
std::vector<HaloColumn> Simulation::halo_columns(int phase, Species s) {
  std::vector<HaloColumn> columns;
  const std::string& name = halo_phases_[static_cast<std::size_t>(phase)];
  ParticleStore& store = state_.particles[s];
  if (phase == 0) {
    columns.push_back({.reals = store.real(Field::coordinates), .components = 3});
    columns.push_back({.reals = store.real(Field::masses)});
  }
  for (const auto& module : modules_) module->halo_columns(name, s, columns);
  return columns;
}

std::size_t Simulation::payload_size(int phase,
                                     const std::array<std::size_t, kNumSpecies>& counts) {
  std::size_t values = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    std::size_t per = 0;
    for (const HaloColumn& column : halo_columns(phase, s))
      per += static_cast<std::size_t>(column.components);
    values += per * counts[k];
  }
  return values;
}

namespace {

void pack_particle(const std::vector<HaloColumn>& columns, std::size_t i, double*& out) {
  for (const HaloColumn& column : columns) {
    const auto c = static_cast<std::size_t>(column.components);
    for (std::size_t q = 0; q < c; ++q)
      *out++ = column.reals.empty() ? std::bit_cast<double>(column.integers[c * i + q])
                                    : column.reals[c * i + q];
  }
}

void unpack_particle(const std::vector<HaloColumn>& columns, std::size_t i, const double*& in) {
  for (const HaloColumn& column : columns) {
    const auto c = static_cast<std::size_t>(column.components);
    for (std::size_t q = 0; q < c; ++q) {
      if (column.reals.empty())
        column.integers[c * i + q] = std::bit_cast<std::int64_t>(*in++);
      else
        column.reals[c * i + q] = *in++;
    }
  }
}

}  // namespace

void Simulation::pack(Peer& peer, int phase) {
  double* out = peer.outbox[phase].data();
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    const std::vector<HaloColumn> columns = halo_columns(phase, s);
    if (columns.empty()) continue;
    const ParticleStore& store = state_.particles[s];
    if (phase == 0 && s == Species::dark_matter && !peer.pseudo.empty()) {
      // Gravity's summaries: the particles that go whole, and the pseudo-particles of the
      // cells that go summarised, each a position and a mass.
      if (columns.size() != 2) fail("internal: dark matter with pseudo-particles carries more");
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
    for (const std::size_t i : peer.send_particles[k]) pack_particle(columns, i, out);
  }
  if (out != peer.outbox[phase].data() + peer.outbox[phase].size())
    fail("internal: halo message {} to rank {} packed {} values for {}", phase, peer.rank,
         out - peer.outbox[phase].data(), peer.outbox[phase].size());
}

std::uint64_t Simulation::unpack(Peer& peer, int phase) {
  const double* in = peer.inbox[phase].data();
  const std::string& name = halo_phases_[static_cast<std::size_t>(phase)];
  std::uint64_t n = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    if (!exchanged_[k]) continue;
    const std::vector<HaloColumn> columns = halo_columns(phase, s);
    if (columns.empty()) continue;
    for (int c : peer.receive_cells) {
      const Cell& cell = cells_.cells[cells_.top_level[c]];
      for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i, ++n)
        unpack_particle(columns, i, in);
      for (const auto& module : modules_) module->after_import(name, s, c);
    }
  }
  return n;
}

tasks::TaskGraph::Start Simulation::make_message(tasks::TaskKind kind, int rank) {
  // The phase by the kind's name: send_X or receive_X of exchange X.
  const std::string& name = kinds_.info(kind).name;
  const bool send = name.starts_with("send_");
  const int phase = halo_phase(std::string_view(name).substr(name.find('_') + 1));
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
