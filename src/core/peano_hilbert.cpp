#include "stardag/peano_hilbert.hpp"

#include <algorithm>
#include <cmath>

namespace stardag {

// Skilling (2004), "Programming the Hilbert curve", AIP Conf. Proc. 707: the axes are
// transformed in place into the "transposed" Hilbert index, whose bits, read across the
// three words from the most significant bit down, are the key.
std::uint64_t peano_hilbert_key(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  std::uint32_t axes[3] = {x, y, z};
  constexpr std::uint32_t top = 1u << (kKeyBitsPerDimension - 1);
  for (std::uint32_t q = top; q > 1; q >>= 1) {
    const std::uint32_t p = q - 1;
    for (int i = 0; i < 3; ++i) {
      if (axes[i] & q) {
        axes[0] ^= p;
      } else {
        const std::uint32_t t = (axes[0] ^ axes[i]) & p;
        axes[0] ^= t;
        axes[i] ^= t;
      }
    }
  }
  axes[1] ^= axes[0];
  axes[2] ^= axes[1];
  std::uint32_t t = 0;
  for (std::uint32_t q = top; q > 1; q >>= 1)
    if (axes[2] & q) t ^= q - 1;
  for (auto& a : axes) a ^= t;

  std::uint64_t key = 0;
  for (int bit = kKeyBitsPerDimension - 1; bit >= 0; --bit) {
    key = (key << 3) | (static_cast<std::uint64_t>((axes[0] >> bit) & 1u) << 2) |
          (static_cast<std::uint64_t>((axes[1] >> bit) & 1u) << 1) |
          static_cast<std::uint64_t>((axes[2] >> bit) & 1u);
  }
  return key;
}

// Skilling's TransposetoAxes: the key's bits back into the transposed index, then the Gray
// decoding and the undoing of the rotations above, in reverse.
std::array<std::uint32_t, 3> peano_hilbert_point(std::uint64_t key) {
  std::array<std::uint32_t, 3> axes{0, 0, 0};
  for (int bit = kKeyBitsPerDimension - 1; bit >= 0; --bit) {
    const auto triple = static_cast<std::uint32_t>((key >> (3 * bit)) & 7u);
    axes[0] |= ((triple >> 2) & 1u) << bit;
    axes[1] |= ((triple >> 1) & 1u) << bit;
    axes[2] |= (triple & 1u) << bit;
  }
  const std::uint32_t t = axes[2] >> 1;
  axes[2] ^= axes[1];
  axes[1] ^= axes[0];
  axes[0] ^= t;
  for (std::uint32_t q = 2; q != kIntegerGridSize; q <<= 1) {
    const std::uint32_t p = q - 1;
    for (int i = 2; i >= 0; --i) {
      if (axes[i] & q) {
        axes[0] ^= p;
      } else {
        const std::uint32_t s = (axes[0] ^ axes[i]) & p;
        axes[0] ^= s;
        axes[i] ^= s;
      }
    }
  }
  return axes;
}

std::array<std::uint32_t, 3> IntegerFrame::to_grid(const double* position) const {
  std::array<std::uint32_t, 3> grid;
  const double scale = static_cast<double>(kIntegerGridSize) / side;
  for (int k = 0; k < 3; ++k) {
    const double g = std::floor((position[k] - origin[k]) * scale);
    grid[k] =
        static_cast<std::uint32_t>(std::clamp(g, 0.0, static_cast<double>(kIntegerGridSize - 1)));
  }
  return grid;
}

}  // namespace stardag
