#include "service/node/config_keys.h"

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string>
#include <vector>

namespace rimodo::service {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The error is about the key: "file:line: KEY: ...", "file: KEY: ..." or "KEY: ...".
bool NamesKey(const std::string& error, std::string_view key) {
  const std::string k = std::string(key) + ":";
  return error.rfind(k, 0) == 0 || error.find(": " + k) != std::string::npos;
}

bool IsInteger(const ConfigKey& k) {
  ServiceConfig c;
  const FieldRef f = k.ref(c);
  return std::holds_alternative<int*>(f) || std::holds_alternative<size_t*>(f);
}

bool IsArray(const ConfigKey& k) {
  ServiceConfig c;
  return std::holds_alternative<std::vector<double>*>(k.ref(c));
}

// Values just outside a row's range, in the file's unit, each with whether it lies below the range.
std::vector<std::pair<double, bool>> Outside(const ConfigKey& k) {
  const KeyRange& r = k.range;
  const bool integer = IsInteger(k);
  if (r.sign) return {{0.0, true}, {2.0, false}, {-2.0, true}};
  std::vector<std::pair<double, bool>> out;
  if (std::isfinite(r.min)) out.push_back({r.min_open ? r.min : integer ? r.min - 1.0 : std::nextafter(r.min, -kInf), true});
  if (std::isfinite(r.max)) out.push_back({r.max_open ? r.max : integer ? r.max + 1.0 : std::nextafter(r.max, kInf), false});
  if (!integer) {
    out.push_back({kInf, false});
    out.push_back({-kInf, false});
    out.push_back({std::numeric_limits<double>::quiet_NaN(), false});
  }
  return out;
}

std::string TomlNumber(double v, bool integer) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  if (integer) return std::to_string(static_cast<int64_t>(v));
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string s = buf;
  if (s.find_first_of(".eE") == std::string::npos) s += ".0";
  return s;
}

// The default array with one element (the first for a value below the range, else the last) replaced.
std::vector<double> ArrayWith(const ConfigKey& k, double v, bool below) {
  ServiceConfig c;
  std::vector<double> a = *std::get<std::vector<double>*>(k.ref(c));
  (below ? a.front() : a.back()) = v;
  return a;
}

// "[section]\nname = value\n" for a key "section.name" (the section may hold dots: wheels.left).
std::string TomlWith(const ConfigKey& k, const std::string& value) {
  const std::string key(k.key);
  const size_t dot = key.rfind('.');
  return "[" + key.substr(0, dot) + "]\n" + key.substr(dot + 1) + " = " + value + "\n";
}

TEST(ConfigKeys, EveryKeyIsInTheTableOnce) {
  std::set<std::string_view> seen;
  for (const ConfigKey& k : ConfigKeys()) {
    EXPECT_TRUE(seen.insert(k.key).second) << k.key;
    EXPECT_EQ(FindConfigKey(k.key), &k);
    EXPECT_FALSE(k.field.empty()) << k.key;
  }
  EXPECT_EQ(FindConfigKey("wheels.left.radius"), nullptr);
}

TEST(ConfigKeys, EveryDefaultLiesInItsRange) {
  for (const ConfigKey& k : ConfigKeys()) {
    ServiceConfig c;
    std::visit(
        [&](auto* field) {
          using T = std::remove_pointer_t<decltype(field)>;
          if constexpr (std::is_same_v<T, std::vector<double>>) {
            for (double v : *field) EXPECT_TRUE(k.range.Contains(v)) << k.key << " = " << v;
          } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
            const double v = k.degrees ? static_cast<double>(*field) * 180.0 / M_PI : static_cast<double>(*field);
            EXPECT_TRUE(k.range.Contains(v)) << k.key << " = " << v << ", range " << k.range.ToString();
          }
        },
        k.ref(c));
  }
}

TEST(ConfigKeys, AValueOutsideItsRangeIsRefusedNamingTheKey) {
  int tested = 0;
  for (const ConfigKey& k : ConfigKeys()) {
    if (!k.numeric()) continue;
    for (auto [v, below] : Outside(k)) {
      std::string value;
      if (IsArray(k)) {
        for (double e : ArrayWith(k, v, below)) value += (value.empty() ? "" : ", ") + TomlNumber(e, false);
        value = "[" + value + "]";
      } else {
        value = TomlNumber(v, IsInteger(k));
      }
      const std::string text = TomlWith(k, value);
      auto c = ParseConfig(text, "x.toml");
      ASSERT_FALSE(c) << text;
      EXPECT_TRUE(NamesKey(c.error(), k.key)) << text << " -> " << c.error();
      ++tested;
    }
  }
  EXPECT_GT(tested, 300);
}

// Check() (the estimator's and the controllers' included) refuses the same values when the field
// is set in code, naming the same key: no range of the table is left to the parser alone.
TEST(ConfigKeys, CheckIsCompleteForEveryNumericKey) {
  int tested = 0;
  for (const ConfigKey& k : ConfigKeys()) {
    if (!k.numeric()) continue;
    for (auto [v, below] : Outside(k)) {
      ServiceConfig c;
      bool representable = true;
      std::visit(
          [&](auto* field) {
            using T = std::remove_pointer_t<decltype(field)>;
            if constexpr (std::is_same_v<T, std::vector<double>>) {
              *field = ArrayWith(k, v, below);
            } else if constexpr (std::is_same_v<T, double>) {
              *field = k.degrees ? v * M_PI / 180.0 : v;
            } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
              representable = v >= static_cast<double>(std::numeric_limits<T>::min()) &&
                              v <= static_cast<double>(std::numeric_limits<T>::max());
              if (representable) *field = static_cast<T>(v);
            }
          },
          k.ref(c));
      if (!representable) continue;
      const Status s = c.Check();
      ASSERT_FALSE(s.ok()) << k.key << " = " << v;
      EXPECT_TRUE(NamesKey(s.message(), k.key)) << k.key << " = " << v << " -> " << s.message();
      ++tested;
    }
  }
  EXPECT_GT(tested, 300);
}

TEST(ConfigKeys, EveryChoiceIsAcceptedAndAnyOtherRefusedNamingTheKey) {
  for (const ConfigKey& k : ConfigKeys()) {
    if (k.choices.empty()) continue;
    std::string_view rest = k.choices;
    while (!rest.empty()) {
      const size_t comma = rest.find(", ");
      const std::string choice(rest.substr(0, comma));
      rest = comma == std::string_view::npos ? std::string_view() : rest.substr(comma + 2);
      auto c = ParseConfig(TomlWith(k, "\"" + choice + "\""), "x.toml");
      EXPECT_TRUE(c) << k.key << " = " << choice << ": " << (c ? "" : c.error());
    }
    auto bad = ParseConfig(TomlWith(k, "\"bogus\""), "x.toml");
    ASSERT_FALSE(bad) << k.key;
    EXPECT_TRUE(NamesKey(bad.error(), k.key)) << bad.error();
  }
}

// The leaf keys of a TOML file: "section.key", "section.sub.key".
std::set<std::string> KeysOf(const std::string& path) {
  std::set<std::string> keys;
  const toml::table root = toml::parse_file(path);
  auto walk = [&](auto&& self, const toml::table& t, const std::string& prefix) -> void {
    for (const auto& [k, node] : t) {
      const std::string full = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (const toml::table* sub = node.as_table()) self(self, *sub, full); else keys.insert(full);
    }
  };
  walk(walk, root, "");
  return keys;
}

TEST(ConfigKeys, TheDeployedFilesUseOnlyTableKeysAndDocumentEveryOne) {
  std::set<std::string> documented;
  for (const char* file : {RIMODO_SOURCE_DIR "/deploy/rimodo.toml", RIMODO_SOURCE_DIR "/deploy/rimodo-control.toml"}) {
    for (const std::string& k : KeysOf(file)) {
      EXPECT_NE(FindConfigKey(k), nullptr) << file << ": " << k;
      documented.insert(k);
    }
  }
  for (const ConfigKey& k : ConfigKeys()) EXPECT_TRUE(documented.count(std::string(k.key))) << k.key << " is in no deploy/*.toml";
}

TEST(ConfigKeys, ARangeReadsAsTheMessageSaysIt) {
  EXPECT_EQ(KeyRange::Positive().ToString(), "> 0");
  EXPECT_EQ(KeyRange::Closed(0.1, 1000).ToString(), "0.1..1000");
  EXPECT_EQ((KeyRange{0.5, 1.0, true, false}).ToString(), "in (0.5, 1]");
  EXPECT_EQ(KeyRange::Sign().ToString(), "-1 or +1");
  EXPECT_FALSE(KeyRange::Finite().Contains(kInf));
  auto c = ParseConfig("[localization]\ngnss_white_std_m = -1.0\n", "x.toml");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error(), "x.toml:2: localization.gnss_white_std_m: must be > 0 m, got -1");
}

}  // namespace
}  // namespace rimodo::service
