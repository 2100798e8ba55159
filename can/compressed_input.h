// A log file as a byte stream, decompressed on the fly when it is gzip or zstd. The kind is found
// from the file's first bytes (1f 8b: gzip; 28 b5 2f fd: zstd), not from its name, so a renamed
// file still reads. Concatenated gzip members and zstd frames are read one after another, as
// zcat and zstdcat do.
//
// A corrupt or cut compressed stream ends the stream early; error() then says why (the caller
// reports it with the file name: no silent short read).
#pragma once

#include <cstdio>
#include <filesystem>
#include <istream>
#include <memory>
#include <streambuf>
#include <string>
#include <vector>

#include "common/expected.h"

namespace rimodo::can {

enum class Compression { kNone, kGzip, kZstd };
const char* ToString(Compression compression);

// Reads `file` (owned, closed on destruction) through the decompressor for `compression`.
class DecompressingBuffer : public std::streambuf {
 public:
  DecompressingBuffer(std::FILE* file, Compression compression);
  ~DecompressingBuffer() override;
  DecompressingBuffer(const DecompressingBuffer&) = delete;
  DecompressingBuffer& operator=(const DecompressingBuffer&) = delete;

  Compression compression() const { return compression_; }
  // Empty while the data is good; else what went wrong (corrupt data, a cut stream, a read error).
  const std::string& error() const { return error_; }
  // Bytes of the file consumed so far (compressed bytes for gzip/zstd): with the file's size, how
  // far a reader has come.
  uint64_t file_bytes_consumed() const;

 protected:
  int_type underflow() override;

 private:
  bool Fill();  // decompresses more into out_; false at the end or on an error
  bool ReadInput();

  std::FILE* file_;
  Compression compression_;
  std::vector<char> in_, out_;
  size_t in_pos_ = 0, in_len_ = 0;
  uint64_t file_bytes_read_ = 0;
  bool input_eof_ = false;
  bool stream_ended_ = true;  // between members/frames (true before the first byte: an empty file is fine)
  struct Codec;
  std::unique_ptr<Codec> codec_;
  std::string error_;
};

// An input stream over a file, plain, gzip or zstd.
class CompressedInput : public std::istream {
 public:
  static Expected<std::unique_ptr<CompressedInput>> Open(const std::filesystem::path& path);
  Compression compression() const { return buffer_.compression(); }
  const std::string& error() const { return buffer_.error(); }
  uint64_t file_bytes_consumed() const { return buffer_.file_bytes_consumed(); }

 private:
  CompressedInput(std::FILE* file, Compression compression);
  DecompressingBuffer buffer_;
};

}  // namespace rimodo::can
