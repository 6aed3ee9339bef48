#include "util/error.h"

#include <cstdio>
#include <cstdlib>

namespace artiface {

void CheckFailed(const char* file, int line, const char* cond, const std::string& msg) {
  std::fprintf(stderr, "%s:%d: check failed: %s%s%s%s\n", file, line, cond,
               msg.empty() ? "" : " (", msg.c_str(), msg.empty() ? "" : ")");
  std::fflush(stderr);
  std::abort();
}

}  // namespace artiface
