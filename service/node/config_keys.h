// Every key of rimodo's config file in one table: the key as the TOML file spells it, the
// ServiceConfig field it sets, its unit and its allowed values. ParseConfig reads the file through
// it (a key not in it is an error), and the Options' Check() messages name the same keys
// (config_keys_test.cc proves they agree, and that deploy/*.toml document every key).
#pragma once

#include <cstddef>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "service/node/config.h"

namespace rimodo::service {

// The allowed values of a number (each element of an array of numbers), in the file's unit. A
// number must always be finite.
struct KeyRange {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false, max_open = false;
  bool sign = false;  // only -1 or +1

  static KeyRange Finite() { return {}; }
  static KeyRange Positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static KeyRange NonNegative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
  // (0, hi]: a safety threshold, bounded so that it cannot disable the detection it sets.
  static KeyRange PositiveAtMost(double hi) { return {0.0, hi, true, false}; }
  static KeyRange AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
  static KeyRange Closed(double lo, double hi) { return {lo, hi, false, false}; }
  static KeyRange Sign() { return {-1.0, 1.0, false, false, true}; }

  bool Contains(double v) const;
  std::string ToString() const;  // "> 0", ">= 1", "0.1..1000", "in (0.5, 1]", "finite", "-1 or +1"
};

// A pointer to the field a key sets.
using FieldRef = std::variant<bool*, int*, size_t*, double*, std::vector<double>*, std::string*, std::vector<std::string>*>;

struct ConfigKey {
  std::string_view key;      // "localization.gnss_white_std_m"
  std::string_view field;    // the ServiceConfig member it sets: "estimator.localization.gnss_white_std_m"
  std::string_view unit;     // of the value in the file ("" for ratios, counts, names)
  KeyRange range;            // numbers only
  std::string_view choices;  // strings: the names allowed, ", "-separated ("" = any string)
  FieldRef (*ref)(ServiceConfig&);
  bool degrees = false;      // written in degrees (unit "deg" or "deg/s"), the field holds radians

  bool numeric() const;  // a number or an array of numbers
};

// The table, in the order of the file's sections.
std::span<const ConfigKey> ConfigKeys();
// nullptr if the key is not rimodo's.
const ConfigKey* FindConfigKey(std::string_view key);

}  // namespace rimodo::service
