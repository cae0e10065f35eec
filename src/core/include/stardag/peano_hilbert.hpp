#pragma once
// Peano-Hilbert keys of integer positions, 21 bits per dimension (a 63-bit key). Keys that
// share their leading 3L bits lie in the same level-L octree cube, so sorting particles by
// key makes every octree cell a contiguous index range.
#include <array>
#include <cstdint>

namespace stardag {

inline constexpr int kKeyBitsPerDimension = 21;
inline constexpr std::uint32_t kIntegerGridSize = 1u << kKeyBitsPerDimension;

// Key of the grid point (x, y, z), each in [0, 2^21).
std::uint64_t peano_hilbert_key(std::uint32_t x, std::uint32_t y, std::uint32_t z);
// The grid point of a key: peano_hilbert_point(peano_hilbert_key(x, y, z)) == {x, y, z}.
std::array<std::uint32_t, 3> peano_hilbert_point(std::uint64_t key);

// Maps positions onto the integer grid: a cube of side `side` from `origin`. Periodic boxes
// use the box itself (its largest side); open problems the bounding cube of the particles.
struct IntegerFrame {
  std::array<double, 3> origin{0.0, 0.0, 0.0};
  double side = 1.0;

  std::array<std::uint32_t, 3> to_grid(const double* position) const;
};

}  // namespace stardag
