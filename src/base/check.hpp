#pragma once

#include <cstdio>
#include <cstdlib>

// Internal invariant: a failure is a bug in evowalk, never bad input, so it aborts with the place.
#define EVOWALK_CHECK(cond)                                                                 \
  do {                                                                                      \
    if (!(cond)) {                                                                          \
      std::fprintf(stderr, "evowalk: internal check failed: %s (%s:%d)\n", #cond, __FILE__, \
                   __LINE__);                                                               \
      std::abort();                                                                         \
    }                                                                                       \
  } while (0)
