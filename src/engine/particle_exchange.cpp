#include "stardag/particle_exchange.hpp"

#include <limits>
#include <numeric>

#include "stardag/error.hpp"

namespace stardag {
namespace {

template <typename T>
void exchange_column(const std::vector<T>& send, std::vector<T>& receive, int components,
                     const std::vector<int>& send_counts, const std::vector<int>& receive_counts,
                     MPI_Datatype type, MPI_Comm comm) {
  const std::size_t ranks = send_counts.size();
  std::vector<int> sc(ranks), rc(ranks), sd(ranks, 0), rd(ranks, 0);
  // MPI counts and displacements are ints: say so rather than overflow.
  long long send_total = 0, receive_total = 0;
  for (std::size_t r = 0; r < ranks; ++r) {
    send_total += static_cast<long long>(send_counts[r]) * components;
    receive_total += static_cast<long long>(receive_counts[r]) * components;
  }
  if (std::max(send_total, receive_total) > std::numeric_limits<int>::max())
    fail("particle exchange: {} values in one message exceed MPI's int counts",
         std::max(send_total, receive_total));
  for (std::size_t r = 0; r < ranks; ++r) {
    sc[r] = send_counts[r] * components;
    rc[r] = receive_counts[r] * components;
    if (r > 0) {
      sd[r] = sd[r - 1] + sc[r - 1];
      rd[r] = rd[r - 1] + rc[r - 1];
    }
  }
  receive.resize(static_cast<std::size_t>(rd[ranks - 1] + rc[ranks - 1]));
  MPI_Alltoallv(send.data(), sc.data(), sd.data(), type, receive.data(), rc.data(), rd.data(), type,
                comm);
}

}  // namespace

ParticleStore exchange_particles(const ParticleStore& store,
                                 const std::vector<std::size_t>& indices,
                                 const std::vector<int>& send_counts, MPI_Comm comm) {
  std::vector<int> receive_counts(send_counts.size(), 0);
  MPI_Alltoall(send_counts.data(), 1, MPI_INT, receive_counts.data(), 1, MPI_INT, comm);
  const std::size_t received =
      std::accumulate(receive_counts.begin(), receive_counts.end(), std::size_t{0});
  ParticleStore incoming = store.empty_like();
  incoming.resize(received);
  for (const FieldInfo& info : all_fields()) {
    if (!store.has(info.field)) continue;
    if (info.type == ValueType::id) {
      std::vector<std::uint64_t> out(indices.size()), in;
      for (std::size_t j = 0; j < indices.size(); ++j) out[j] = store.ids()[indices[j]];
      exchange_column(out, in, 1, send_counts, receive_counts, MPI_UINT64_T, comm);
      std::copy(in.begin(), in.end(), incoming.ids().begin());
    } else if (info.type == ValueType::integer) {
      const auto column = store.integer(info.field);
      std::vector<std::int64_t> out(indices.size()), in;
      for (std::size_t j = 0; j < indices.size(); ++j) out[j] = column[indices[j]];
      exchange_column(out, in, 1, send_counts, receive_counts, MPI_INT64_T, comm);
      std::copy(in.begin(), in.end(), incoming.integer(info.field).begin());
    } else {
      const auto column = store.real(info.field);
      const int c = info.components;
      std::vector<double> out(indices.size() * static_cast<std::size_t>(c)), in;
      for (std::size_t j = 0; j < indices.size(); ++j)
        for (int q = 0; q < c; ++q) out[c * j + q] = column[c * indices[j] + q];
      exchange_column(out, in, c, send_counts, receive_counts, MPI_DOUBLE, comm);
      std::copy(in.begin(), in.end(), incoming.real(info.field).begin());
    }
  }
  return incoming;
}

}  // namespace stardag
