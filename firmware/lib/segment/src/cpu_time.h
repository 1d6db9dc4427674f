// CPU time of the calling thread: what each pipeline stage costs, whatever else the machine runs.
#pragma once

#include <cstdint>
#include <ctime>

namespace poolcap::segment {

inline uint64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return uint64_t(ts.tv_sec) * 1000000000ull + uint64_t(ts.tv_nsec);
}

}  // namespace poolcap::segment
