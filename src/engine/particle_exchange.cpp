#include "stardag/particle_exchange.hpp"

#include <limits>
#include <numeric>

#include "stardag/error.hpp"

namespace stardag {
namespace {

// One column's values of the particles sent, `components` per particle: the counts per rank
// are the particles' times the components.
template <typename T>
void exchange_column(const std::vector<T>& send, std::vector<T>& receive, int components,
                     const std::vector<int>& send_counts, const std::vector<int>& receive_counts,
                     MPI_Comm comm) {
  std::vector<int> counts(send_counts.size()), receiving(send_counts.size());
  for (std::size_t r = 0; r < counts.size(); ++r) {
    const long long n = static_cast<long long>(send_counts[r]) * components;
    const long long m = static_cast<long long>(receive_counts[r]) * components;
    if (std::max(n, m) > std::numeric_limits<int>::max())
      fail("particle exchange: {} values in one message exceed MPI's int counts", std::max(n, m));
    counts[r] = static_cast<int>(n);
    receiving[r] = static_cast<int>(m);
  }
  receive = exchange_grouped(send, counts, receiving, comm);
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
      exchange_column(out, in, 1, send_counts, receive_counts, comm);
      std::copy(in.begin(), in.end(), incoming.ids().begin());
    } else if (info.type == ValueType::integer) {
      const auto column = store.integer(info.field);
      std::vector<std::int64_t> out(indices.size()), in;
      for (std::size_t j = 0; j < indices.size(); ++j) out[j] = column[indices[j]];
      exchange_column(out, in, 1, send_counts, receive_counts, comm);
      std::copy(in.begin(), in.end(), incoming.integer(info.field).begin());
    } else {
      const auto column = store.real(info.field);
      const int c = info.components;
      std::vector<double> out(indices.size() * static_cast<std::size_t>(c)), in;
      for (std::size_t j = 0; j < indices.size(); ++j)
        for (int q = 0; q < c; ++q) out[c * j + q] = column[c * indices[j] + q];
      exchange_column(out, in, c, send_counts, receive_counts, comm);
      std::copy(in.begin(), in.end(), incoming.real(info.field).begin());
    }
  }
  return incoming;
}

}  // namespace stardag
