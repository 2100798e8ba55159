#include "dbc/database.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "dbc/parser.h"

namespace rimodo::dbc {
namespace {

uint64_t MessageKey(uint32_t id, bool is_extended) {
  return (static_cast<uint64_t>(is_extended) << 32) | id;
}

}  // namespace

const Signal* Message::FindSignal(std::string_view signal_name) const {
  for (const Signal& s : signals) {
    if (s.name == signal_name) return &s;
  }
  return nullptr;
}

std::optional<int64_t> Message::IntAttribute(std::string_view attribute) const {
  auto it = attributes.find(std::string(attribute));
  if (it == attributes.end()) return std::nullopt;
  if (const auto* i = std::get_if<int64_t>(&it->second)) return *i;
  return std::nullopt;
}

std::string Diagnostic::ToString() const {
  return file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " + message;
}

namespace {

// The whole file at once: mapped (a regular file: no copy, and MAP_POPULATE maps it in one call
// instead of a page fault per 4 KB), else read in blocks (a pipe, /dev/stdin). Growing a string
// a character at a time from an istreambuf_iterator was a tenth of `dbc check` in copies and
// page faults.
class FileText {
 public:
  ~FileText() {
    if (map_ != nullptr) ::munmap(map_, size_);
  }
  Status Open(const std::filesystem::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return MakeError("cannot open DBC file " + path.string());
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
      size_ = static_cast<size_t>(st.st_size);
      void* map = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (map != MAP_FAILED) {
        ::close(fd);
        map_ = map;
        text_ = std::string_view(static_cast<const char*>(map), size_);
        return Status::Ok();
      }
      size_ = 0;
    }
    char block[65536];
    for (;;) {
      const ssize_t n = ::read(fd, block, sizeof(block));
      if (n == 0) break;
      if (n < 0) {
        if (errno == EINTR) continue;
        ::close(fd);
        return MakeError("cannot read DBC file " + path.string() + ": " + std::strerror(errno));
      }
      copy_.append(block, static_cast<size_t>(n));
    }
    ::close(fd);
    text_ = copy_;
    return Status::Ok();
  }
  std::string_view text() const { return text_; }

 private:
  void* map_ = nullptr;
  size_t size_ = 0;
  std::string copy_;
  std::string_view text_;
};

}  // namespace

Expected<Database> Database::LoadFile(const std::filesystem::path& path, const LoadOptions& options) {
  // A directory opens on Linux and fails on the first read (`dbc check /tmp` aborted once).
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return MakeError("DBC file " + path.string() + " is a directory");
  FileText file;
  if (Status st = file.Open(path); !st.ok()) return MakeError(st.message());
  return LoadString(file.text(), path.string(), options);
}

Expected<Database> Database::LoadString(std::string_view text, std::string_view name, const LoadOptions& options) {
  // Parsed in place when already UTF-8 (nearly always): no copy of the file.
  std::string converted;
  std::string_view utf8 = text;
  if (utf8.substr(0, 3) == "\xEF\xBB\xBF") utf8.remove_prefix(3);
  if (!IsValidUtf8(utf8)) {
    converted = ToUtf8(text);
    utf8 = converted;
  }
  Database db = Parser(utf8, std::string(name)).Parse();
  if (options.strict && !db.warnings_.empty()) {
    std::string message = db.warnings_.front().ToString();
    if (db.warnings_.size() > 1) message += " (and " + std::to_string(db.warnings_.size() - 1) + " more)";
    return MakeError(message);
  }
  return db;
}

const Message* Database::FindMessage(uint32_t id, bool is_extended) const {
  auto it = index_by_key_.find(MessageKey(id, is_extended));
  return it == index_by_key_.end() ? nullptr : &messages_[it->second];
}

const Message* Database::FindMessage(std::string_view message_name) const {
  auto it = index_by_name_.find(message_name);
  return it == index_by_name_.end() ? nullptr : &messages_[it->second];
}

Status Database::Merge(const Database& other) {
  for (const Message& m : other.messages_) {
    if (const Message* existing = FindMessage(m.id, m.is_extended)) {
      return MakeError("cannot merge message " + m.name + ": id " + std::to_string(m.id) +
                       " is already used by message " + existing->name);
    }
    if (FindMessage(m.name) != nullptr) {
      return MakeError("cannot merge message " + m.name + ": the name is already used");
    }
  }
  messages_.insert(messages_.end(), other.messages_.begin(), other.messages_.end());
  warnings_.insert(warnings_.end(), other.warnings_.begin(), other.warnings_.end());
  for (const std::string& node : other.nodes_) {
    if (std::find(nodes_.begin(), nodes_.end(), node) == nodes_.end()) nodes_.push_back(node);
  }
  Reindex();
  return Status::Ok();
}

// Duplicate ids or names (reported as warnings when loading): the first one wins.
void Database::Reindex() {
  index_by_key_.clear();
  index_by_name_.clear();
  for (size_t i = 0; i < messages_.size(); ++i) {
    index_by_key_.emplace(MessageKey(messages_[i].id, messages_[i].is_extended), i);
    index_by_name_.emplace(messages_[i].name, i);
  }
}

}  // namespace rimodo::dbc
