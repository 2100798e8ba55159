// The DBC and candump subcommands (decode, dbc check, encode) as both binaries declare them: the
// rimodo front end (front_main.cc), which runs them itself without loading the estimator's solver
// stack, and rimodo-full, which has every subcommand (main.cc).
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "service/tools/dbc_commands.h"

namespace rimodo::service {

class DbcCli {
 public:
  explicit DbcCli(CLI::App& app) {
    decode_ = app.add_subcommand("decode", "Decode a candump log (or stdin) with DBC files, like cantools decode, checking E2E");
    decode_->add_option("--dbc", decode_options_.dbcs, "DBC file (repeatable; the first that knows an id decodes it)")
        ->required()->allow_extra_args(false)->check(CLI::ExistingFile);
    decode_->add_flag("--json", decode_options_.json, "One JSON object a line (choice names as strings, E2E state)");
    decode_->add_flag("--no-choices", decode_numbers_, "Print values with a VAL_ choice as numbers, not names");
    decode_->add_flag("--strict", decode_options_.strict,
                      "Exit 4 also when a frame has an unknown id or a problem (a bad line always does)");
    decode_->add_option("log", decode_options_.input,
                        "candump log (-L, the default format, -ta or -tA; plain, gzip or zstd), or - for stdin")
        ->capture_default_str();

    auto* dbc = app.add_subcommand("dbc", "DBC file tools");
    dbc->require_subcommand(1);
    check_ = dbc->add_subcommand("check", "Print a DBC file's warnings and a summary");
    check_->add_flag("--strict", check_strict_, "Fail (exit 4, input data) if there are warnings");
    check_->add_option("file", check_files_, "DBC file(s)")->required();

    encode_ = app.add_subcommand("encode", "Encode a message from physical values; prints 123#0102... for cansend");
    encode_->add_option("--dbc", encode_options_.dbcs, "DBC file (repeatable)")
        ->required()->allow_extra_args(false)->check(CLI::ExistingFile);
    encode_->add_flag("--clamp", encode_options_.clamp, "Clamp values outside [min, max] instead of failing");
    encode_->add_option("--counter", encode_options_.counter, "COUNTER of an E2E-protected message")->capture_default_str();
    encode_->add_option("message", encode_options_.message, "Message name")->required();
    encode_->add_option("values", encode_options_.assignments, "SIGNAL=VALUE (a number or a choice name)");
  }
  // After parsing: the exit code of the DBC subcommand given, or nullopt if it was another one.
  std::optional<int> Dispatch() {
    decode_options_.choices = !decode_numbers_;
    if (*decode_) return RunDecode(decode_options_, std::cin, std::cout, std::cerr);
    if (*check_) return RunDbcCheck(check_files_, check_strict_, std::cout, std::cerr);
    if (*encode_) return RunEncode(encode_options_, std::cout, std::cerr);
    return std::nullopt;
  }
  // The first command-line words the front end runs itself; anything else goes to rimodo-full.
  static bool Handles(std::string_view first_word) {
    return first_word == "decode" || first_word == "dbc" || first_word == "encode";
  }

 private:
  CLI::App* decode_ = nullptr;
  CLI::App* check_ = nullptr;
  CLI::App* encode_ = nullptr;
  DecodeCommandOptions decode_options_;
  bool decode_numbers_ = false;
  std::vector<std::filesystem::path> check_files_;
  bool check_strict_ = false;
  EncodeCommandOptions encode_options_;
};

}  // namespace rimodo::service
