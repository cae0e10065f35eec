#pragma once
// Moving particles between ranks: the one all-to-all that domain migration and the halo
// import share, field by field from the field registry.
#include <mpi.h>

#include <cstddef>
#include <limits>
#include <type_traits>
#include <vector>

#include "stardag/error.hpp"
#include "stardag/particles.hpp"

namespace stardag {

// The all-to-all every exchange of values between ranks goes through: send[0..) holds the
// values for rank 0 (counts[0] of them), then rank 1's, ...; returns what this rank receives,
// ordered by source rank, each source's in the order it sent them. T is sent as its bytes (one
// contiguous MPI type per value, so counts stay values, not bytes). Fails, naming the count,
// when a message would exceed MPI's int counts. Collective.
template <typename T>
std::vector<T> exchange_grouped(const std::vector<T>& send, const std::vector<int>& counts,
                                MPI_Comm comm);
// The same when the counts this rank receives are known (one all-to-all fewer).
template <typename T>
std::vector<T> exchange_grouped(const std::vector<T>& send, const std::vector<int>& counts,
                                const std::vector<int>& receive_counts, MPI_Comm comm);
// The same from one list per destination rank.
template <typename T>
std::vector<T> exchange_values(const std::vector<std::vector<T>>& outgoing, MPI_Comm comm) {
  std::vector<T> send;
  std::vector<int> counts;
  for (const std::vector<T>& to : outgoing) {
    send.insert(send.end(), to.begin(), to.end());
    counts.push_back(static_cast<int>(to.size()));
  }
  return exchange_grouped(send, counts, comm);
}

// Sends store's particles indices[0..) to the ranks, the first send_counts[0] to rank 0, the
// next send_counts[1] to rank 1, ... (every field the store has), and returns what this rank
// receives, ordered by source rank, each source's in the order it sent them. Collective.
ParticleStore exchange_particles(const ParticleStore& store,
                                 const std::vector<std::size_t>& indices,
                                 const std::vector<int>& send_counts, MPI_Comm comm);

template <typename T>
std::vector<T> exchange_grouped(const std::vector<T>& send, const std::vector<int>& counts,
                                MPI_Comm comm) {
  std::vector<int> receive_counts(counts.size(), 0);
  MPI_Alltoall(counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, comm);
  return exchange_grouped(send, counts, receive_counts, comm);
}

template <typename T>
std::vector<T> exchange_grouped(const std::vector<T>& send, const std::vector<int>& counts,
                                const std::vector<int>& receive_counts, MPI_Comm comm) {
  static_assert(std::is_trivially_copyable_v<T>);
  const std::size_t ranks = counts.size();
  std::vector<int> send_offsets(ranks, 0), receive_offsets(ranks, 0);
  // MPI counts and displacements are ints: say so rather than overflow.
  long long send_total = 0, receive_total = 0;
  for (std::size_t r = 0; r < ranks; ++r) {
    send_total += counts[r];
    receive_total += receive_counts[r];
  }
  if (std::max(send_total, receive_total) > std::numeric_limits<int>::max())
    fail("particle exchange: {} values in one message exceed MPI's int counts",
         std::max(send_total, receive_total));
  for (std::size_t r = 1; r < ranks; ++r) {
    send_offsets[r] = send_offsets[r - 1] + counts[r - 1];
    receive_offsets[r] = receive_offsets[r - 1] + receive_counts[r - 1];
  }
  std::vector<T> receive(static_cast<std::size_t>(receive_total));
  MPI_Datatype type;
  MPI_Type_contiguous(static_cast<int>(sizeof(T)), MPI_BYTE, &type);
  MPI_Type_commit(&type);
  MPI_Alltoallv(send.data(), counts.data(), send_offsets.data(), type, receive.data(),
                receive_counts.data(), receive_offsets.data(), type, comm);
  MPI_Type_free(&type);
  return receive;
}

}  // namespace stardag
