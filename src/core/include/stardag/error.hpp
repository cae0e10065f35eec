#pragma once
// One error type for every bad input a user can give us. main() catches it and prints the
// single line `stardag: error: <what>` the contract promises, then exits non-zero.
#include <fmt/format.h>

#include <stdexcept>
#include <string>

namespace stardag {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace stardag
