#include "service/daemon/freshness_store.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace rimodo::service {
namespace {

class FreshnessFile : public ::testing::Test {
 protected:
  std::filesystem::path dir_ = std::filesystem::temp_directory_path() /
                               ("rimodo-freshness-" + std::to_string(::getpid()) + "-" +
                                ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::path file_ = dir_ / "freshness";
  void SetUp() override { std::filesystem::create_directories(dir_); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
};

TEST_F(FreshnessFile, IsAFirstStartWhenMissingAndReadsBackWhatWasWrittenWithMode0600) {
  auto first = ReadFreshnessFile(file_);
  ASSERT_TRUE(first) << first.error();
  EXPECT_EQ(first->tx_next, 1u);
  EXPECT_TRUE(first->rx_latest.empty());
  FreshnessState s;
  s.tx_next = 123456789012;
  s.rx_latest = {{768, 52113}, {272, 7}};
  ASSERT_TRUE(WriteFreshnessFile(file_, s).ok());
  auto back = ReadFreshnessFile(file_);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(back->tx_next, s.tx_next);
  EXPECT_EQ(back->rx_latest, s.rx_latest);
  struct stat st {};
  ASSERT_EQ(::stat(file_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_FALSE(std::filesystem::exists(file_.string() + ".tmp"));
}

TEST_F(FreshnessFile, NamesTheLineThatIsNotAFreshness) {
  std::ofstream(file_) << "# ok\ntx 5\nrx 768 x\n";
  auto state = ReadFreshnessFile(file_);
  ASSERT_FALSE(state);
  EXPECT_EQ(state.kind(), ErrorKind::kConfig);
  EXPECT_NE(state.error().find("freshness:3:"), std::string::npos) << state.error();
}

TEST_F(FreshnessFile, ASignerThatCrashedStartsAboveEverythingItReservedAndACleanStopGivesBackTheRest) {
  FreshnessKeeper first(file_);
  auto start = first.Start();
  ASSERT_TRUE(start);
  EXPECT_EQ(start->tx_next, 1u);
  // Signs 40 000 frames; kept every few seconds; then crashes (no stopping Keep).
  ASSERT_TRUE(first.Keep(40'001, {{768, 40'000}}, false).ok());
  FreshnessKeeper after_crash(file_);
  auto again = after_crash.Start();
  ASSERT_TRUE(again);
  EXPECT_GT(again->tx_next, 40'001u) << "a value the crashed run may have used would be a replay";
  EXPECT_EQ(again->rx_latest.at(768), 40'000u);
  // A clean stop writes what it really used up to.
  ASSERT_TRUE(after_crash.Keep(again->tx_next + 10, {{768, 40'000}}, true).ok());
  EXPECT_EQ(ReadFreshnessFile(file_)->tx_next, again->tx_next + 10);
}

}  // namespace
}  // namespace rimodo::service
