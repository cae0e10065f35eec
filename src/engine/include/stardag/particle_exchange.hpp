#pragma once
// Moving particles between ranks: the one all-to-all that domain migration and the halo
// import share, field by field from the field registry.
#include <mpi.h>

#include <cstddef>
#include <vector>

#include "stardag/particles.hpp"

namespace stardag {

// Sends store's particles indices[0..) to the ranks, the first send_counts[0] to rank 0, the
// next send_counts[1] to rank 1, ... (every field the store has), and returns what this rank
// receives, ordered by source rank, each source's in the order it sent them. Collective.
ParticleStore exchange_particles(const ParticleStore& store,
                                 const std::vector<std::size_t>& indices,
                                 const std::vector<int>& send_counts, MPI_Comm comm);

}  // namespace stardag
