// Status and Expected<T>: expected failures are returned, never thrown or exit()ed.
// A small stand-in for C++23 std::expected (g++ 12 in C++20 mode has none); the
// interface mirrors it (has_value, value, error, operator*, operator->) so the switch
// later is mechanical.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace rimodo {

// What kind of failure an error is: what the user has to fix. Each kind is one process exit code,
// the same for every subcommand (common/exit_code.h, README "Exit codes").
enum class ErrorKind {
  kUsage,        // the command line is wrong: a flag, an argument, a combination of them
  kConfig,       // the config file, or a DBC it names, is invalid
  kInput,        // an input file's content is malformed: a candump log line, truth.csv, a DBC given as input
  kRuntime,      // the run failed: a file or CAN interface cannot be opened, read or written; anything else
  kInterrupted,  // stopped by SIGINT/SIGTERM before it finished
};

// The error side: a human-readable message that says what was wrong and where, and its kind.
struct Error {
  std::string message;
  ErrorKind kind = ErrorKind::kRuntime;
};

inline Error MakeError(ErrorKind kind, std::string message) { return Error{std::move(message), kind}; }
// An error of kind kRuntime: the generic failure (exit code 1), never claiming that the user's
// command line, config or input is at fault unless the code that knows says so. Code that knows the
// kind passes it where the error is made; a caller that knows more (that the DBC came from the
// config, say) makes the error again with its kind: MakeError(ErrorKind::kConfig, e.error()).
inline Error MakeError(std::string message) { return MakeError(ErrorKind::kRuntime, std::move(message)); }

template <typename T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}          // NOLINT: implicit like std::expected
  Expected(Error error) : v_(std::move(error)) {}      // NOLINT

  bool has_value() const { return v_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & {
    assert(has_value() && "Expected::value() on an error");
    return std::get<0>(v_);
  }
  const T& value() const& {
    assert(has_value() && "Expected::value() on an error");
    return std::get<0>(v_);
  }
  T&& value() && {
    assert(has_value() && "Expected::value() on an error");
    return std::get<0>(std::move(v_));
  }
  const std::string& error() const {
    assert(!has_value() && "Expected::error() on a value");
    return std::get<1>(v_).message;
  }
  // The error's kind; pass it on with the message: MakeError(e.kind(), e.error()).
  ErrorKind kind() const {
    assert(!has_value() && "Expected::kind() on a value");
    return std::get<1>(v_).kind;
  }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }  // as std::expected: *Make() moves out
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Error> v_;
};

// Status: success or an error message and its kind.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : ok_(false), message_(std::move(error.message)), kind_(error.kind) {}  // NOLINT
  static Status Ok() { return Status(); }
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const std::string& message() const { return message_; }
  // The error's kind (meaningless when ok()).
  ErrorKind kind() const { return kind_; }

 private:
  bool ok_ = true;
  std::string message_;
  ErrorKind kind_ = ErrorKind::kRuntime;
};

}  // namespace rimodo
