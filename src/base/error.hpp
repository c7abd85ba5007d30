#pragma once

#include <stdexcept>
#include <string>

namespace evowalk {

// Bad input from the user (job file, argument, genome string): main prints it and exits with 2.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace evowalk
