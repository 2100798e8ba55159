#include "can/compressed_input.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "can/candump_log.h"

namespace rimodo::can {
namespace {

std::filesystem::path TempPath(const std::string& name) {
  return std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
}

std::string SomeLog(int frames) {
  std::string text;
  for (int i = 0; i < frames; ++i) {
    char line[64];
    std::snprintf(line, sizeof(line), "(%d.%06d) can0 123#%04X\n", 100 + i / 1000, (i % 1000) * 1000, i & 0xFFFF);
    text += line;
  }
  return text;
}

std::string Gzip(const std::string& text) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, text.size()) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(text.data()));
  z.avail_in = static_cast<uInt>(text.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

std::string Zstd(const std::string& text) {
  std::string out(ZSTD_compressBound(text.size()), '\0');
  const size_t n = ZSTD_compress(out.data(), out.size(), text.data(), text.size(), 3);
  EXPECT_FALSE(ZSTD_isError(n));
  out.resize(n);
  return out;
}

void Write(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string ReadAll(const std::filesystem::path& path, std::string* error) {
  auto in = CompressedInput::Open(path);
  EXPECT_TRUE(in) << in.error();
  if (!in) return "";
  std::string text((std::istreambuf_iterator<char>(**in)), std::istreambuf_iterator<char>());
  *error = (*in)->error();
  return text;
}

TEST(CompressedInput, ReadsPlainGzipAndZstdFilesToTheSameBytes) {
  const std::string text = SomeLog(20000);  // ~500 kB: several buffers of input and output
  const auto path = TempPath("compressed");
  for (const auto& [bytes, kind] : std::vector<std::pair<std::string, Compression>>{
           {text, Compression::kNone}, {Gzip(text), Compression::kGzip}, {Zstd(text), Compression::kZstd}}) {
    Write(path, bytes);
    auto in = CompressedInput::Open(path);
    ASSERT_TRUE(in) << in.error();
    EXPECT_EQ((*in)->compression(), kind);
    std::string error;
    EXPECT_EQ(ReadAll(path, &error), text) << ToString(kind);
    EXPECT_EQ(error, "") << ToString(kind);
  }
  std::filesystem::remove(path);
}

TEST(CompressedInput, ReadsConcatenatedGzipMembersAndZstdFramesLikeZcat) {
  const std::string a = SomeLog(10), b = SomeLog(7);
  const auto path = TempPath("concatenated");
  std::string error;
  Write(path, Gzip(a) + Gzip(b));
  EXPECT_EQ(ReadAll(path, &error), a + b);
  EXPECT_EQ(error, "");
  Write(path, Zstd(a) + Zstd(b));
  EXPECT_EQ(ReadAll(path, &error), a + b);
  EXPECT_EQ(error, "");
  std::filesystem::remove(path);
}

TEST(CompressedInput, ACutOrCorruptStreamIsAnErrorNotAShortRead) {
  const std::string text = SomeLog(5000);
  const auto path = TempPath("cut");
  for (const std::string& packed : {Gzip(text), Zstd(text)}) {
    std::string error;
    Write(path, packed.substr(0, packed.size() / 2));
    ReadAll(path, &error);
    EXPECT_NE(error.find("cut short"), std::string::npos) << error;
    std::string corrupt = packed;
    for (size_t i = 20; i < 60; ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5A);
    Write(path, corrupt);
    ReadAll(path, &error);
    EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
  }
  std::filesystem::remove(path);
}

TEST(CompressedInput, TheCandumpReaderReadsACompressedLogAndFailsOnACutOne) {
  const std::string text = SomeLog(3000);
  const auto path = TempPath("reader.log.zst");
  Write(path, Zstd(text));
  auto reader = CandumpReader::Open(path);
  ASSERT_TRUE(reader) << reader.error();
  int n = 0;
  while (reader->Next()) ++n;
  EXPECT_EQ(n, 3000);
  EXPECT_FALSE(reader->failed()) << reader->status().message();
  const std::string packed = Gzip(text);
  Write(path, packed.substr(0, packed.size() - 10));  // the gzip trailer and a little data gone
  auto cut = CandumpReader::Open(path);
  ASSERT_TRUE(cut) << cut.error();
  while (cut->Next()) {
  }
  EXPECT_TRUE(cut->failed());
  EXPECT_NE(cut->status().message().find("gzip stream is cut short"), std::string::npos) << cut->status().message();
  std::filesystem::remove(path);
}

TEST(CompressedInput, AnEmptyFileIsAnEmptyStream) {
  const auto path = TempPath("empty");
  Write(path, "");
  std::string error;
  EXPECT_EQ(ReadAll(path, &error), "");
  EXPECT_EQ(error, "");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace rimodo::can
