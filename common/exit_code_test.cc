#include "common/exit_code.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace rimodo {
namespace {

constexpr ErrorKind kAllKinds[] = {ErrorKind::kUsage, ErrorKind::kConfig, ErrorKind::kInput, ErrorKind::kRuntime,
                                   ErrorKind::kInterrupted};

TEST(ExitCode, IsTheDocumentedCodeOfEachKind) {
  EXPECT_EQ(ExitCode(ErrorKind::kRuntime), 1);
  EXPECT_EQ(ExitCode(ErrorKind::kUsage), 2);
  EXPECT_EQ(ExitCode(ErrorKind::kConfig), 3);
  EXPECT_EQ(ExitCode(ErrorKind::kInput), 4);
  EXPECT_EQ(ExitCode(ErrorKind::kInterrupted), 130);
}

TEST(ExitCode, GivesEveryKindItsOwnRowAndNoneTheSuccessCode) {
  std::set<int> codes;
  std::set<std::string_view> names;
  for (ErrorKind kind : kAllKinds) {
    int rows = 0;
    for (const ExitCodeRow& row : kExitCodes) rows += row.kind == kind ? 1 : 0;
    EXPECT_EQ(rows, 1) << ErrorKindName(kind);
    EXPECT_NE(ExitCode(kind), kExitSuccess) << ErrorKindName(kind);
    codes.insert(ExitCode(kind));
    names.insert(ErrorKindName(kind));
  }
  EXPECT_EQ(codes.size(), std::size(kAllKinds));
  EXPECT_EQ(names.size(), std::size(kAllKinds));
}

TEST(ExitCode, IsSuccessForAnOkStatusOrAValueAndTheKindsCodeForAnError) {
  EXPECT_EQ(ExitCode(Status::Ok()), kExitSuccess);
  EXPECT_EQ(ExitCode(Expected<int>(7)), kExitSuccess);
  EXPECT_EQ(ExitCode(Status(MakeError(ErrorKind::kConfig, "x: bad"))), 3);
  EXPECT_EQ(ExitCode(Expected<int>(MakeError(ErrorKind::kInput, "log:3: bad"))), 4);
}

TEST(ExitCode, OfAnErrorMadeWithoutAKindIsTheGenericFailure) {
  EXPECT_EQ(ExitCode(Status(MakeError("something failed"))), 1);
}

// The README's table ("| 3 | config | ..."), so the documentation and the code cannot disagree.
TEST(ExitCode, TableIsTheOneTheReadmeDocuments) {
  std::ifstream in(std::string(RIMODO_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(in) << "README.md";
  std::stringstream text;
  text << in.rdbuf();
  for (const ExitCodeRow& row : kExitCodes) {
    const std::string cell = "| " + std::to_string(row.code) + " | " + std::string(row.name) + " |";
    EXPECT_NE(text.str().find(cell), std::string::npos) << "README.md has no row starting " << cell;
  }
  EXPECT_NE(text.str().find("| 0 | success |"), std::string::npos);
}

}  // namespace
}  // namespace rimodo
