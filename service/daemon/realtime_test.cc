#include "service/daemon/realtime.h"

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>

#include "service/daemon/solver_worker.h"

namespace rimodo::service {
namespace {

// Puts the calling thread under SCHED_FIFO for the test (as the unit's CPUSchedulingPolicy=fifo
// does), and back to SCHED_OTHER after. Needs CAP_SYS_NICE (root, or RLIMIT_RTPRIO).
class UnderFifo : public ::testing::Test {
 protected:
  void SetUp() override {
    sched_param param{};
    param.sched_priority = 1;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) != 0) {
      GTEST_SKIP() << "this process may not use SCHED_FIFO (no CAP_SYS_NICE): the real-time cases are not tested here";
    }
    getrlimit(RLIMIT_RTTIME, &saved_);
  }
  void TearDown() override {
    sched_param param{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &param);
    setrlimit(RLIMIT_RTTIME, &saved_);
  }
  rlimit saved_{};
};

TEST_F(UnderFifo, TheSolverThreadRunsAtNormalPriorityWhileItsCreatorKeepsFifo) {
  ASSERT_TRUE(ThreadIsRealtime());
  SolverWorker worker(estimator::LocalizerSolver::Options{});
  EXPECT_EQ(worker.thread_policy(), SCHED_OTHER);
  EXPECT_TRUE(ThreadIsRealtime()) << "the I/O thread keeps its policy";
  worker.Stop();
}

TEST_F(UnderFifo, RealtimeCpuIsCappedWhenUnlimitedAndAGivenLimitIsKept) {
  rlimit unlimited{RLIM_INFINITY, RLIM_INFINITY};
  if (setrlimit(RLIMIT_RTTIME, &unlimited) != 0) GTEST_SKIP() << "cannot raise RLIMIT_RTTIME here";
  auto capped = CapRealtimeCpu({std::chrono::milliseconds(300), std::chrono::milliseconds(600)});
  ASSERT_TRUE(capped) << capped.error();
  EXPECT_NE(capped->find("set to 300000 us"), std::string::npos) << *capped;
  rlimit now{};
  ASSERT_EQ(getrlimit(RLIMIT_RTTIME, &now), 0);
  EXPECT_EQ(now.rlim_cur, 300000u);
  EXPECT_EQ(now.rlim_max, 600000u);

  auto again = CapRealtimeCpu();  // LimitRTTIME= of the unit, or the first call: kept
  ASSERT_TRUE(again);
  EXPECT_NE(again->find("as given"), std::string::npos) << *again;
  ASSERT_EQ(getrlimit(RLIMIT_RTTIME, &now), 0);
  EXPECT_EQ(now.rlim_cur, 300000u);
}

TEST(Realtime, DoesNothingForAThreadAtNormalPriority) {
  ASSERT_FALSE(ThreadIsRealtime());
  auto left = LeaveRealtime();
  ASSERT_TRUE(left);
  EXPECT_FALSE(*left);
  auto capped = CapRealtimeCpu();
  ASSERT_TRUE(capped);
  EXPECT_EQ(*capped, "");
  SolverWorker worker(estimator::LocalizerSolver::Options{});
  EXPECT_EQ(worker.thread_policy(), SCHED_OTHER);
}

}  // namespace
}  // namespace rimodo::service
