// The daemons under a real-time policy (the unit's CPUSchedulingPolicy=fifo): only the I/O loop
// keeps it. The localizer's solver thread drops to SCHED_OTHER (a solve may take milliseconds and
// must not delay a frame), and RLIMIT_RTTIME bounds the CPU a real-time thread may take without
// blocking, so a loop that spins is stopped (SIGXCPU, then SIGKILL) instead of starving the machine.
#pragma once

#include <chrono>
#include <string>

#include "common/expected.h"

namespace rimodo::service {

// True if the calling thread runs under SCHED_FIFO or SCHED_RR.
bool ThreadIsRealtime();

// Moves the calling thread to SCHED_OTHER at nice 0 if it is real-time (inherited from its
// creator). Allowed without privileges (sched(7)). Returns whether it changed anything.
Expected<bool> LeaveRealtime();

struct RealtimeCpuLimit {
  std::chrono::microseconds soft{1'000'000};  // SIGXCPU after this much CPU without blocking
  std::chrono::microseconds hard{2'000'000};  // SIGKILL
};
// If the calling thread is real-time and RLIMIT_RTTIME is unlimited, sets it to `limit` (a limit
// the unit already set, LimitRTTIME=, is kept). Returns what it did, for the log; "" if nothing.
Expected<std::string> CapRealtimeCpu(RealtimeCpuLimit limit = {});

}  // namespace rimodo::service
