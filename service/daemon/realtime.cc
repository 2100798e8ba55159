#include "service/daemon/realtime.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>

namespace rimodo::service {

bool ThreadIsRealtime() {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return false;
  return policy == SCHED_FIFO || policy == SCHED_RR;
}

Expected<bool> LeaveRealtime() {
  if (!ThreadIsRealtime()) return false;
  sched_param param{};
  param.sched_priority = 0;
  if (const int err = pthread_setschedparam(pthread_self(), SCHED_OTHER, &param); err != 0) {
    return MakeError(std::string("cannot leave the real-time policy: ") + std::strerror(err));
  }
  return true;
}

Expected<std::string> CapRealtimeCpu(RealtimeCpuLimit limit) {
  if (!ThreadIsRealtime()) return std::string();
  rlimit current{};
  if (getrlimit(RLIMIT_RTTIME, &current) != 0) {
    return MakeError(std::string("getrlimit(RLIMIT_RTTIME): ") + std::strerror(errno));
  }
  if (current.rlim_cur != RLIM_INFINITY) {
    return "RLIMIT_RTTIME " + std::to_string(current.rlim_cur) + " us, as given";
  }
  rlimit wanted{};
  wanted.rlim_cur = static_cast<rlim_t>(limit.soft.count());
  wanted.rlim_max = static_cast<rlim_t>(limit.hard.count());
  if (current.rlim_max != RLIM_INFINITY && wanted.rlim_max > current.rlim_max) wanted.rlim_max = current.rlim_max;
  if (wanted.rlim_cur > wanted.rlim_max) wanted.rlim_cur = wanted.rlim_max;
  if (setrlimit(RLIMIT_RTTIME, &wanted) != 0) {
    return MakeError(std::string("setrlimit(RLIMIT_RTTIME): ") + std::strerror(errno));
  }
  return "RLIMIT_RTTIME set to " + std::to_string(wanted.rlim_cur) + " us (hard " + std::to_string(wanted.rlim_max) +
         " us): a real-time loop that spins gets SIGXCPU";
}

}  // namespace rimodo::service
