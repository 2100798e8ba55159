#include "common/expected.h"

#include <gtest/gtest.h>

namespace rimodo {
namespace {

Expected<int> ParsePositive(int x) {
  if (x <= 0) return MakeError("x must be positive, got " + std::to_string(x));
  return x;
}

TEST(Expected, HoldsTheValueWhenTheCallSucceeds) {
  auto r = ParsePositive(3);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(*r, 3);
}

TEST(Expected, CarriesTheMessageWhenTheCallFails) {
  auto r = ParsePositive(-2);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), "x must be positive, got -2");
}

TEST(Status, IsOkByDefaultAndCarriesAnErrorMessageOtherwise) {
  EXPECT_TRUE(Status::Ok().ok());
  Status s = MakeError("bad");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.message(), "bad");
}

TEST(Expected, CarriesTheKindTheErrorWasMadeWith) {
  Expected<int> r = MakeError(ErrorKind::kInput, "log:3: bad line");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.kind(), ErrorKind::kInput);
  EXPECT_EQ(r.error(), "log:3: bad line");
}

TEST(Status, KeepsTheKindOfTheErrorAndDefaultsToRuntime) {
  Status config = MakeError(ErrorKind::kConfig, "can.interfaces: empty");
  EXPECT_EQ(config.kind(), ErrorKind::kConfig);
  Status plain = MakeError("write failed");
  EXPECT_EQ(plain.kind(), ErrorKind::kRuntime);
}

}  // namespace
}  // namespace rimodo
