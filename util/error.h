// Errors: one mechanism per kind of failure (see docs/architecture.md).
//  - A broken invariant is a bug: ARTIFACE_CHECK aborts with the file, line and condition.
//  - Bad input (a file, an option, the data) throws InputError; its message names the
//    file, line, column, observation or parameter at fault. Callers at the command-line or
//    GUI boundary catch it, report it and exit non-zero without leaving a partial output.
#pragma once

#include <stdexcept>
#include <string>

namespace artiface {

/// Bad input: a malformed file, an impossible option, data that cannot be modelled.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

/// Aborts the process after printing `file:line: check failed: cond (message)`.
[[noreturn]] void CheckFailed(const char* file, int line, const char* cond, const std::string& msg);

}  // namespace artiface

#define ARTIFACE_CHECK(cond)                                              \
  do {                                                                    \
    if (!(cond)) ::artiface::CheckFailed(__FILE__, __LINE__, #cond, {}); \
  } while (0)

#define ARTIFACE_CHECK_MSG(cond, msg)                                      \
  do {                                                                     \
    if (!(cond)) ::artiface::CheckFailed(__FILE__, __LINE__, #cond, msg); \
  } while (0)
