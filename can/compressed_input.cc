#include "can/compressed_input.h"

#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>

namespace rimodo::can {

namespace {
constexpr size_t kInputBytes = 1 << 16;
constexpr size_t kOutputBytes = 1 << 17;
}  // namespace

const char* ToString(Compression compression) {
  switch (compression) {
    case Compression::kNone: return "plain";
    case Compression::kGzip: return "gzip";
    case Compression::kZstd: return "zstd";
  }
  return "?";
}

struct DecompressingBuffer::Codec {
  z_stream z{};
  bool z_ready = false;
  ZSTD_DStream* zstd = nullptr;
  ~Codec() {
    if (z_ready) inflateEnd(&z);
    if (zstd != nullptr) ZSTD_freeDStream(zstd);
  }
};

DecompressingBuffer::DecompressingBuffer(std::FILE* file, Compression compression)
    : file_(file), compression_(compression), in_(kInputBytes), out_(kOutputBytes), codec_(std::make_unique<Codec>()) {
  if (compression_ == Compression::kGzip) {
    // 15 + 32: a gzip or zlib header, detected by zlib.
    if (inflateInit2(&codec_->z, 15 + 32) != Z_OK) {
      error_ = "cannot start the gzip decompressor";
    } else {
      codec_->z_ready = true;
    }
  } else if (compression_ == Compression::kZstd) {
    codec_->zstd = ZSTD_createDStream();
    if (codec_->zstd == nullptr || ZSTD_isError(ZSTD_initDStream(codec_->zstd))) error_ = "cannot start the zstd decompressor";
  }
  setg(out_.data(), out_.data(), out_.data());
}

DecompressingBuffer::~DecompressingBuffer() {
  if (file_ != nullptr) std::fclose(file_);
}

bool DecompressingBuffer::ReadInput() {
  if (in_pos_ < in_len_) return true;
  if (input_eof_) return false;
  in_len_ = std::fread(in_.data(), 1, in_.size(), file_);
  file_bytes_read_ += in_len_;
  in_pos_ = 0;
  if (in_len_ == 0) {
    input_eof_ = true;
    if (std::ferror(file_)) error_ = std::string("read error: ") + std::strerror(errno);
    return false;
  }
  return true;
}

bool DecompressingBuffer::Fill() {
  if (!error_.empty()) return false;
  if (compression_ == Compression::kNone) {
    const size_t n = std::fread(out_.data(), 1, out_.size(), file_);
    file_bytes_read_ += n;
    if (n == 0 && std::ferror(file_)) error_ = std::string("read error: ") + std::strerror(errno);
    setg(out_.data(), out_.data(), out_.data() + n);
    return n > 0;
  }
  for (;;) {
    if (!ReadInput()) {
      if (error_.empty() && !stream_ended_) error_ = std::string(ToString(compression_)) + " stream is cut short";
      return false;
    }
    size_t produced = 0;
    if (compression_ == Compression::kGzip) {
      z_stream& z = codec_->z;
      if (stream_ended_ && in_pos_ < in_len_) {  // a next member (or the first)
        stream_ended_ = false;
      }
      z.next_in = reinterpret_cast<Bytef*>(in_.data() + in_pos_);
      z.avail_in = static_cast<uInt>(in_len_ - in_pos_);
      z.next_out = reinterpret_cast<Bytef*>(out_.data());
      z.avail_out = static_cast<uInt>(out_.size());
      const int rc = inflate(&z, Z_NO_FLUSH);
      in_pos_ = in_len_ - z.avail_in;
      produced = out_.size() - z.avail_out;
      if (rc == Z_STREAM_END) {
        stream_ended_ = true;
        inflateReset(&z);
      } else if (rc != Z_OK && rc != Z_BUF_ERROR) {
        error_ = std::string("corrupt gzip data: ") + (z.msg != nullptr ? z.msg : "inflate failed");
        return false;
      }
    } else {
      stream_ended_ = false;
      ZSTD_inBuffer input{in_.data(), in_len_, in_pos_};
      ZSTD_outBuffer output{out_.data(), out_.size(), 0};
      const size_t rc = ZSTD_decompressStream(codec_->zstd, &output, &input);
      in_pos_ = input.pos;
      produced = output.pos;
      if (ZSTD_isError(rc)) {
        error_ = std::string("corrupt zstd data: ") + ZSTD_getErrorName(rc);
        return false;
      }
      if (rc == 0) stream_ended_ = true;  // a frame is complete
    }
    if (produced > 0) {
      setg(out_.data(), out_.data(), out_.data() + produced);
      return true;
    }
  }
}

uint64_t DecompressingBuffer::file_bytes_consumed() const {
  if (compression_ == Compression::kNone) return file_bytes_read_ - static_cast<uint64_t>(egptr() - gptr());
  return file_bytes_read_ - (in_len_ - in_pos_);
}

DecompressingBuffer::int_type DecompressingBuffer::underflow() {
  if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
  if (!Fill()) return traits_type::eof();
  return traits_type::to_int_type(*gptr());
}

CompressedInput::CompressedInput(std::FILE* file, Compression compression)
    : std::istream(nullptr), buffer_(file, compression) {
  rdbuf(&buffer_);
}

Expected<std::unique_ptr<CompressedInput>> CompressedInput::Open(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return MakeError(ErrorKind::kInput, "'" + path.string() + "' is a directory");
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return MakeError("cannot open '" + path.string() + "': " + std::strerror(errno));
  unsigned char magic[4] = {0, 0, 0, 0};
  const size_t n = std::fread(magic, 1, sizeof(magic), file);
  Compression compression = Compression::kNone;
  if (n >= 2 && magic[0] == 0x1f && magic[1] == 0x8b) {
    compression = Compression::kGzip;
  } else if (n == 4 && magic[0] == 0x28 && magic[1] == 0xb5 && magic[2] == 0x2f && magic[3] == 0xfd) {
    compression = Compression::kZstd;
  }
  std::rewind(file);
  std::unique_ptr<CompressedInput> in(new CompressedInput(file, compression));
  if (!in->error().empty()) return MakeError("'" + path.string() + "': " + in->error());
  return in;
}

}  // namespace rimodo::can
