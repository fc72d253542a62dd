// Result of an operation on user input: ok, or a message that names what was wrong.
// Bad input never throws out of the World API and never changes anything: every operation
// validates first (world.h).
#pragma once

#include <string>
#include <utility>

namespace mass_spring_sim {

struct Status {
  bool ok = true;
  std::string message;

  static Status success(std::string msg = {}) { return Status{true, std::move(msg)}; }
  static Status error(std::string msg) { return Status{false, std::move(msg)}; }
  explicit operator bool() const { return ok; }
};

}  // namespace mass_spring_sim
