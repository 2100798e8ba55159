#include "dbc/parser.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <charconv>
#include <cmath>
#include <cstring>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "dbc/codec.h"

namespace rimodo::dbc {
namespace {

constexpr uint32_t kExtendedFlag = 0x80000000u;
constexpr uint32_t kIndependentSignalsId = 0xC0000000u;  // CANdb++'s VECTOR__INDEPENDENT_SIG_MSG
constexpr std::string_view kNoNode = "Vector__XXX";

// Every keyword that may start a statement, sorted. Statements we do not use are skipped silently.
constexpr std::array<std::string_view, 37> kKeywords = {
    "BA_",          "BA_DEF_",       "BA_DEF_DEF_",      "BA_DEF_DEF_REL_",    "BA_DEF_DEF_SGTYPE_",
    "BA_DEF_REL_",  "BA_DEF_SGTYPE_", "BA_REL_",         "BA_SGTYPE_",         "BO_",
    "BO_TX_BU_",    "BS_",           "BU_",              "BU_BO_REL_",         "BU_EV_REL_",
    "BU_SG_REL_",   "CAT_",          "CAT_DEF_",         "CM_",                "ENVVAR_DATA_",
    "EV_",          "EV_DATA_",      "FILTER",           "NS_",                "NS_DESC_",
    "SGTYPE_",      "SGTYPE_VAL_",   "SG_",              "SG_MUL_VAL_",        "SIGTYPE_VALTYPE_",
    "SIG_GROUP_",   "SIG_TYPE_DEF_", "SIG_TYPE_REF_",    "SIG_VALTYPE_",       "VAL_",
    "VAL_TABLE_",   "VERSION"};

// True if an identifier is a keyword: decided once per token, when it is made (a set lookup per
// AtStatementStart was a tenth of the parse). All keywords end in '_' but two.
bool IsKeyword(std::string_view text) {
  if (text.size() < 3 || (text.back() != '_' && text != "VERSION" && text != "FILTER")) return false;
  if (text.size() == 3) {  // BO_, SG_, BA_, CM_ ...: the most frequent, without a search
    const char a = text[0], b = text[1];
    return (a == 'B' && (b == 'O' || b == 'A' || b == 'S' || b == 'U')) || (a == 'S' && b == 'G') ||
           (a == 'C' && b == 'M') || (a == 'E' && b == 'V') || (a == 'N' && b == 'S');
  }
  return std::binary_search(kKeywords.begin(), kKeywords.end(), text);
}

// Character classes by table: one load per character in the tokenizer's loops.
enum : uint8_t { kSpace = 1, kName = 2, kNumberStart = 4 };
constexpr std::array<uint8_t, 256> kCharClass = [] {
  std::array<uint8_t, 256> t{};
  for (const char c : {' ', '\t', '\r', '\f', '\v'}) t[static_cast<uint8_t>(c)] = kSpace;
  for (int c = 'a'; c <= 'z'; ++c) t[static_cast<size_t>(c)] = kName;
  for (int c = 'A'; c <= 'Z'; ++c) t[static_cast<size_t>(c)] = kName;
  for (int c = '0'; c <= '9'; ++c) t[static_cast<size_t>(c)] = kName | kNumberStart;
  t['_'] = kName;
  for (const char c : {'+', '-', '.'}) t[static_cast<uint8_t>(c)] = kNumberStart;
  return t;
}();
uint8_t ClassOf(char c) { return kCharClass[static_cast<uint8_t>(c)]; }

bool IsIdentifierChar(char c) { return (ClassOf(c) & kName) != 0; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// Length of the number at the start of `s` (digits, fraction, exponent), 0 if none.
size_t ScanNumber(std::string_view s) {
  size_t i = 0;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) ++i;
  size_t digits = 0;
  while (i < s.size() && IsDigit(s[i])) ++i, ++digits;
  if (i < s.size() && s[i] == '.') {
    ++i;
    while (i < s.size() && IsDigit(s[i])) ++i, ++digits;
  }
  if (digits == 0) return 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    size_t j = i + 1;
    if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
    if (j < s.size() && IsDigit(s[j])) {
      while (j < s.size() && IsDigit(s[j])) ++j;
      i = j;
    }
  }
  return i;
}

bool ParseDoubleText(std::string_view s, double* out) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  // Most factors, offsets and bounds are small integers: exact without from_chars.
  const bool negative = !s.empty() && s[0] == '-';
  const std::string_view digits = s.substr(negative ? 1 : 0);
  if (!digits.empty() && digits.size() <= 15 &&
      std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    uint64_t v = 0;
    for (const char c : digits) v = v * 10 + static_cast<uint64_t>(c - '0');
    *out = negative ? -static_cast<double>(v) : static_cast<double>(v);
    return true;
  }
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && end == s.data() + s.size();
}

// Integers: decimal (int64, or uint64 stored as its bit pattern) or 0x hex.
bool ParseIntText(std::string_view s, int64_t* out) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    base = 16;
  }
  const char* end = s.data() + s.size();
  auto [p, ec] = std::from_chars(s.data(), end, *out, base);
  if (ec == std::errc() && p == end) return true;
  uint64_t u = 0;
  auto [q, ec2] = std::from_chars(s.data(), end, u, base);
  if (ec2 == std::errc() && q == end) {
    *out = static_cast<int64_t>(u);
    return true;
  }
  return false;
}

// cp1252 code points for bytes 0x80..0x9F (0 = undefined there, kept as the latin-1 C1 control).
constexpr uint16_t kCp1252High[32] = {
    0x20AC, 0,      0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021, 0x02C6, 0x2030, 0x0160,
    0x2039, 0x0152, 0,      0x017D, 0,      0,      0x2018, 0x2019, 0x201C, 0x201D, 0x2022,
    0x2013, 0x2014, 0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0,      0x017E, 0x0178};

}  // namespace

bool IsValidUtf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    // ASCII, 8 bytes at a time: DBC files are nearly all ASCII.
    if (i + 8 <= s.size()) {
      uint64_t w = 0;
      std::memcpy(&w, s.data() + i, sizeof(w));
      if ((w & 0x8080808080808080ull) == 0) {
        i += 8;
        continue;
      }
    }
    const auto c = static_cast<unsigned char>(s[i]);
    size_t extra = 0;
    uint32_t min = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      extra = 1, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      extra = 2, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      extra = 3, min = 0x10000;
    } else {
      return false;
    }
    if (i + extra >= s.size()) return false;
    uint32_t cp = c & (0x3F >> extra);
    for (size_t k = 1; k <= extra; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += extra + 1;
  }
  return true;
}

namespace {

void AppendUtf8(uint32_t cp, std::string* out) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

std::string DescribeToken(std::string_view kind, std::string_view text) {
  return std::string(kind) + " '" + std::string(text) + "'";
}

std::string HexId(uint32_t id) {
  char buf[16];
  const auto r = std::to_chars(buf, buf + sizeof(buf), id, 16);
  return "0x" + std::string(buf, r.ptr);
}

}  // namespace

std::string ToUtf8(std::string_view bytes) {
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  if (IsValidUtf8(bytes)) return std::string(bytes);
  std::string out;
  out.reserve(bytes.size() + bytes.size() / 8);
  for (const char ch : bytes) {
    const auto c = static_cast<unsigned char>(ch);
    uint32_t cp = c;
    if (c >= 0x80 && c < 0xA0 && kCp1252High[c - 0x80] != 0) cp = kCp1252High[c - 0x80];
    AppendUtf8(cp, &out);
  }
  return out;
}

Parser::Parser(std::string_view text, std::string file_name) : text_(text), file_(std::move(file_name)) {}

// ---------------------------------------------------------------------------------------------
// Tokenizer

// Tokens are made as the parser asks for them, into a small array that Parse() empties between
// statements: a whole file's tokens (40 bytes per 2-3 bytes of text, 12 MB for the 807 KB Ford
// file) were most of `dbc check`'s time as page faults, and stayed out of the cache.
void Parser::TokenizeOne() {
  const size_t n = text_.size();
  size_t i = lex_.at;
  while (i < n) {
    const char c = text_[i];
    if (c == '\n') {
      ++lex_.line;
      ++i;
      lex_.line_begin = i;
      lex_.line_start = true;
      continue;
    }
    if (ClassOf(c) & kSpace) {
      ++i;
      continue;
    }
    if (c == '/' && i + 1 < n && text_[i + 1] == '/') {  // comment to the end of the line
      const void* eol = std::memchr(text_.data() + i, '\n', n - i);
      i = eol == nullptr ? n : static_cast<size_t>(static_cast<const char*>(eol) - text_.data());
      continue;
    }
    break;
  }
  Token& token = tokens_.emplace_back();  // filled in place
  token.line = lex_.line;
  token.column = static_cast<int>(i - lex_.line_begin) + 1;
  token.line_start = lex_.line_start;
  if (i >= n) {
    token.kind = TokenKind::kEnd;
    token.line_start = true;
    lex_.done = true;
    lex_.at = n;
    return;
  }
  lex_.line_start = false;
  const char c = text_[i];
  if (c == '"') {
    token.kind = TokenKind::kString;
    ++i;
    const size_t begin = i;
    bool closed = false;
    bool escaped = false;
    std::string unescaped;
    while (i < n) {
      const char d = text_[i];
      if (d == '\\' && i + 1 < n && (text_[i + 1] == '"' || text_[i + 1] == '\\')) {
        if (!escaped) unescaped.assign(std::string_view(text_.data() + begin, i - begin));
        escaped = true;
        unescaped.push_back(text_[i + 1]);
        i += 2;
        continue;
      }
      if (d == '"') {
        closed = true;
        break;
      }
      if (d == '\n') {
        ++lex_.line;
        lex_.line_begin = i + 1;
      }
      if (escaped) unescaped.push_back(d);
      ++i;
    }
    if (escaped) {
      token.text = unescaped_.emplace_back(std::move(unescaped));
    } else {
      token.text = std::string_view(text_.data() + begin, i - begin);
    }
    if (closed) ++i;
    if (!closed) Warn(token.line, token.column, "unterminated string");
  } else {
    const size_t number = ClassOf(c) & kNumberStart ? ScanNumber(std::string_view(text_.data() + i, n - i)) : 0;
    const bool followed_by_name = i + number < n && IsIdentifierChar(text_[i + number]);
    if (number > 0 && !followed_by_name) {
      token.kind = TokenKind::kNumber;
      token.text = std::string_view(text_.data() + i, number);
      i += number;
    } else if (IsIdentifierChar(c)) {  // names may start with a digit ("2017_6")
      size_t j = i;
      while (j < n && IsIdentifierChar(text_[j])) ++j;
      token.kind = TokenKind::kIdentifier;
      token.text = std::string_view(text_.data() + i, j - i);
      token.keyword = IsKeyword(token.text);
      i = j;
      if (token.keyword && token.line_start && token.text == "SG_") {
        size_t line_end = 0;
        if (LexSignalLine(i, &signals_lexed_.emplace_back(), &line_end)) {
          token.end_line = lex_.line;
          token.end_column = static_cast<int>(i - lex_.line_begin) + 1;
          Token& rest = tokens_.emplace_back();  // `token` may have moved
          rest.kind = TokenKind::kSignal;
          rest.text = std::string_view(text_.data() + i, line_end - i);
          rest.line = lex_.line;
          rest.column = static_cast<int>(i - lex_.line_begin) + 1;
          rest.end_line = lex_.line;
          rest.end_column = static_cast<int>(line_end - lex_.line_begin) + 1;
          rest.index = static_cast<uint32_t>(signals_lexed_.size() - 1);
          lex_.at = line_end;
          return;
        }
        signals_lexed_.pop_back();
      }
    } else {
      token.kind = TokenKind::kPunct;
      token.text = std::string_view(text_.data() + i, 1);
      ++i;
    }
  }
  token.end_line = lex_.line;
  token.end_column = static_cast<int>(i - lex_.line_begin) + 1;
  lex_.at = i;
}

// A few dozen tokens per call: a line or two, the lookahead a statement needs.
void Parser::TokenizeNext() {
  for (int k = 0; k < 32 && !lex_.done; ++k) TokenizeOne();
}

const Parser::Token& Parser::PeekSlow(size_t ahead) {
  while (pos_ + ahead >= tokens_.size() && !lex_.done) TokenizeNext();
  return tokens_[std::min(pos_ + ahead, tokens_.size() - 1)];
}

const Parser::Token& Parser::Next() {
  const Token& token = Peek();
  if (token.kind != TokenKind::kEnd) ++pos_;
  return token;
}

// Drops the tokens before the previous one (Fail() looks back one token). Only between statements:
// statements hold no reference into the array.
void Parser::DropConsumedTokens() {
  if (pos_ < 1024 && signals_lexed_.size() < 64) return;
  tokens_.erase(tokens_.begin(), tokens_.begin() + static_cast<std::ptrdiff_t>(pos_ - 1));
  pos_ = 1;
  // The signals of the kSignal tokens dropped go too: the rest are renumbered.
  uint32_t first = static_cast<uint32_t>(signals_lexed_.size());
  for (const Token& t : tokens_) {
    if (t.kind == TokenKind::kSignal) first = std::min(first, t.index);
  }
  signals_lexed_.erase(signals_lexed_.begin(), signals_lexed_.begin() + first);
  for (Token& t : tokens_) {
    if (t.kind == TokenKind::kSignal) t.index -= first;
  }
}

// The SG_ line after its keyword in one pass over the text, for the usual form
//   name [M|mN|mNM] : start|length@order sign (factor,offset) [min|max] "unit" receivers
// with spaces or tabs between the parts. Anything else (a comment, a line break, a string with
// an escape, a name or number the tokenizer would read otherwise, a value the token path warns
// about) returns false, and the tokens are made as usual: the token path decides, and reports,
// everything that is not plain. Two thirds of a parse were SG_ lines through the tokens.
bool Parser::LexSignalLine(size_t at, Signal* out, size_t* end) const {
  const std::string_view t = text_;
  const size_t n = t.size();
  size_t i = at;
  auto blanks = [&] {
    while (i < n && (t[i] == ' ' || t[i] == '\t' || t[i] == '\r' || t[i] == '\f' || t[i] == '\v')) ++i;
  };
  // A name as the tokenizer reads it: must not start with a digit (it might be a number).
  auto name = [&](std::string_view* v) {
    if (i >= n || !IsIdentifierChar(t[i]) || IsDigit(t[i])) return false;
    const size_t b = i;
    while (i < n && IsIdentifierChar(t[i])) ++i;
    *v = t.substr(b, i - b);
    return true;
  };
  auto punct = [&](char c) {
    blanks();
    if (i >= n || t[i] != c) return false;
    ++i;
    return true;
  };
  // A number token exactly as the tokenizer cuts it.
  auto number = [&](std::string_view* v) {
    blanks();
    const size_t len = i < n && (ClassOf(t[i]) & kNumberStart) ? ScanNumber(t.substr(i)) : 0;
    if (len == 0 || (i + len < n && IsIdentifierChar(t[i + len]))) return false;
    *v = t.substr(i, len);
    i += len;
    return true;
  };
  auto small_uint = [&](uint32_t* v) {
    std::string_view digits;
    if (!number(&digits) || digits.size() > 9 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return IsDigit(c); })) {
      return false;
    }
    *v = 0;
    for (const char c : digits) *v = *v * 10 + static_cast<uint32_t>(c - '0');
    return true;
  };
  auto real = [&](double* v) {
    std::string_view text;
    return number(&text) && ParseDoubleText(text, v);
  };

  Signal& s = *out;  // a fresh Signal; left as is on failure (the caller drops it)
  std::string_view v;
  blanks();
  if (!name(&v)) return false;
  s.name = v;
  blanks();
  if (i < n && t[i] != ':') {
    if (!name(&v)) return false;
    if (v == "M") {
      s.mux_role = MuxRole::kMultiplexor;
    } else if (v.size() >= 2 && v[0] == 'm') {
      const bool nested = v.back() == 'M';
      const std::string_view digits = v.substr(1, v.size() - 1 - (nested ? 1 : 0));
      const auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), s.mux_value);
      if (digits.empty() || ec != std::errc() || p != digits.data() + digits.size()) return false;
      s.mux_role = nested ? MuxRole::kMultiplexedMultiplexor : MuxRole::kMultiplexed;
    } else {
      return false;
    }
  }
  if (!punct(':') || !small_uint(&s.start_bit) || !punct('|') || !small_uint(&s.length) || !punct('@')) return false;
  blanks();
  if (i + 1 >= n || (t[i] != '0' && t[i] != '1') || !(t[i + 1] == '+' || t[i + 1] == '-' || t[i + 1] == ' ')) {
    return false;
  }
  s.byte_order = t[i] == '1' ? ByteOrder::kLittleEndian : ByteOrder::kBigEndian;
  ++i;
  blanks();
  if (i >= n || (t[i] != '+' && t[i] != '-')) return false;
  s.is_signed = t[i] == '-';
  ++i;
  if (!punct('(') || !real(&s.factor) || !punct(',') || !real(&s.offset) || !punct(')')) return false;
  if (!punct('[') || !real(&s.minimum) || !punct('|') || !real(&s.maximum) || !punct(']')) return false;
  if (!punct('"')) return false;
  const size_t unit_begin = i;
  while (i < n && t[i] != '"' && t[i] != '\\' && t[i] != '\n') ++i;
  if (i >= n || t[i] != '"') return false;
  s.unit = t.substr(unit_begin, i - unit_begin);
  ++i;
  std::array<std::string_view, 8> receivers;  // more than 8: through the tokens
  size_t count = 0;
  for (;;) {  // receivers to the end of the line
    blanks();
    if (i >= n || t[i] == '\n') break;
    if (t[i] == ',') {
      ++i;
      continue;
    }
    if (!name(&v) || count == receivers.size()) return false;
    if (v != kNoNode) receivers[count++] = v;
  }
  s.receivers.assign(receivers.begin(), receivers.begin() + static_cast<std::ptrdiff_t>(count));
  if (s.length == 0 || s.length > 64 || s.start_bit >= 512) return false;  // the token path reports it
  *end = i;
  return true;
}

bool Parser::AtStatementStart() {
  const Token& t = Peek();
  if (t.kind == TokenKind::kEnd) return true;
  return t.line_start && t.keyword;
}

// Skips the rest of a statement: up to and including ';', or up to the next line-start keyword.
void Parser::SkipStatement() {
  while (!AtStatementStart()) {
    const Token& t = Next();
    if (t.kind == TokenKind::kPunct && t.text == ";") return;
  }
}

// ---------------------------------------------------------------------------------------------
// Diagnostics and expectations

void Parser::Warn(int line, int column, std::string message) {
  diagnostics_.push_back(Diagnostic{file_, line, column, std::move(message)});
}

bool Parser::Fail(std::string_view expected) {
  const Token& t = Peek();
  std::string found;
  switch (t.kind) {
    case TokenKind::kEnd: found = "end of file"; break;
    case TokenKind::kString: found = DescribeToken("string", t.text.substr(0, 40)); break;
    case TokenKind::kNumber: found = DescribeToken("number", t.text); break;
    case TokenKind::kIdentifier:
      found = AtStatementStart() ? "the next statement '" + std::string(t.text) + "'" : DescribeToken("name", t.text);
      break;
    case TokenKind::kPunct: found = "'" + std::string(t.text) + "'"; break;
    case TokenKind::kSignal: found = "a signal definition"; break;
  }
  if (AtStatementStart() && pos_ > 0) {
    // Something is missing at the end of the statement: point there, not at the next line.
    const Token& last = tokens_[pos_ - 1];
    if (t.kind != TokenKind::kEnd) found += " on line " + std::to_string(t.line);
    Warn(last.end_line, last.end_column, "expected " + std::string(expected) + ", found " + found);
    return false;
  }
  Warn(t.line, t.column, "expected " + std::string(expected) + ", found " + found);
  return false;
}

bool Parser::PeekPunct(char c) {
  const Token& t = Peek();
  return t.kind == TokenKind::kPunct && t.text[0] == c;
}

bool Parser::PeekIdentifier(std::string_view text) {
  const Token& t = Peek();
  return t.kind == TokenKind::kIdentifier && t.text == text;
}

bool Parser::AcceptPunct(char c) {
  if (!PeekPunct(c)) return false;
  Next();
  return true;
}

bool Parser::ExpectPunct(char c) {
  if (AcceptPunct(c)) return true;
  return Fail("'" + std::string(1, c) + "'");
}

bool Parser::ExpectIdentifier(std::string* out, std::string_view what) {
  if (Peek().kind != TokenKind::kIdentifier || AtStatementStart()) return Fail(what);
  *out = Next().text;
  return true;
}

bool Parser::ExpectString(std::string* out, std::string_view what) {
  if (Peek().kind != TokenKind::kString) return Fail(what);
  *out = Next().text;
  return true;
}

bool Parser::ExpectDouble(double* out, std::string_view what) {
  if (Peek().kind != TokenKind::kNumber || !ParseDoubleText(Peek().text, out)) return Fail(what);
  Next();
  return true;
}

bool Parser::ExpectInt(int64_t* out, std::string_view what) {
  const Token& t = Peek();
  if ((t.kind != TokenKind::kNumber && t.kind != TokenKind::kIdentifier) || AtStatementStart() ||
      !ParseIntText(t.text, out)) {
    return Fail(what);
  }
  Next();
  return true;
}

bool Parser::ExpectUint32(uint32_t* out, std::string_view what) {
  int64_t v = 0;
  const size_t at = pos_;
  if (!ExpectInt(&v, what)) return false;
  if (v < 0 || v > 0xFFFFFFFFll) {
    pos_ = at;
    return Fail(what);
  }
  *out = static_cast<uint32_t>(v);
  return true;
}

bool Parser::SkipToSemicolon() {
  while (!AtStatementStart()) {
    if (AcceptPunct(';')) return true;
    Next();
  }
  return true;  // tolerate a missing ';' in statements we ignore anyway
}

// ---------------------------------------------------------------------------------------------
// Statements

Database Parser::Parse() {
  tokens_.reserve(256);  // statements are short; a long VAL_ grows it
  while (Peek().kind != TokenKind::kEnd) {
    DropConsumedTokens();
    const Token& t = Peek();
    if (!t.keyword) {
      Fail("a DBC keyword");
      Next();
      SkipStatement();
      continue;
    }
    const std::string_view keyword = Next().text;
    if (keyword != "SG_") block_ = BlockState::kNone;
    if (!ParseStatement(keyword)) SkipStatement();
  }
  Finish();

  Database db;
  db.version_ = std::move(version_);
  db.nodes_ = std::move(nodes_);
  db.messages_ = std::move(messages_);
  db.warnings_ = std::move(diagnostics_);
  db.Reindex();
  return db;
}

bool Parser::ParseStatement(std::string_view keyword) {
  const Token at = tokens_[pos_ - 1];  // a copy: more tokens may move the array
  if (keyword == "SG_") return ParseSignal(at);  // most statements: signals, then attributes
  if (keyword == "BA_") return ParseAttribute();
  if (keyword == "BO_") return ParseMessage(at);
  if (keyword == "VAL_") return ParseValueDescriptions();
  if (keyword == "VERSION") return ParseVersion();
  if (keyword == "NS_") return ParseNewSymbols();
  if (keyword == "BS_") return ParseBitTiming();
  if (keyword == "BU_") return ParseNodes();
  if (keyword == "VAL_TABLE_") return ParseValueTable();
  if (keyword == "CM_") return ParseComment();
  if (keyword == "BA_DEF_") return ParseAttributeDefinition();
  if (keyword == "BA_DEF_DEF_") return ParseAttributeDefault();
  if (keyword == "SIG_VALTYPE_") return ParseSignalValueType();
  if (keyword == "SG_MUL_VAL_") return ParseExtendedMultiplexing();
  return SkipToSemicolon();  // known but unused
}

bool Parser::ParseVersion() { return ExpectString(&version_, "the version string"); }

// NS_ : followed by a list of symbol names, one per line; nothing in it is needed.
bool Parser::ParseNewSymbols() {
  if (!ExpectPunct(':')) return false;
  while (Peek().kind == TokenKind::kIdentifier) {
    const std::string_view name = Peek().text;
    if (name == "BS_" || name == "BU_" || name == "BO_" || name == "VERSION") break;
    const Token& after = Peek(1);
    if (!after.line_start && after.kind != TokenKind::kIdentifier) break;  // a statement, not a name
    Next();
  }
  return true;
}

// BS_: [baudrate : BTR1 , BTR2 ;]
bool Parser::ParseBitTiming() {
  if (!ExpectPunct(':')) return false;
  while (!AtStatementStart()) {
    if (AcceptPunct(';')) break;
    Next();
  }
  return true;
}

bool Parser::ParseNodes() {
  if (!ExpectPunct(':')) return false;
  while (!AtStatementStart()) {
    if (AcceptPunct(',')) continue;
    std::string node;
    if (!ExpectIdentifier(&node, "a node name")) return false;
    nodes_.push_back(std::move(node));
  }
  return true;
}

bool Parser::ParseValueTable() {
  std::string name;
  if (!ExpectIdentifier(&name, "a value table name")) return false;
  while (!PeekPunct(';')) {
    int64_t key = 0;
    std::string text;
    if (!ExpectInt(&key, "a value or ';'") || !ExpectString(&text, "a value description")) return false;
  }
  return ExpectPunct(';');
}

// BO_ id name: length transmitter
bool Parser::ParseMessage(const Token& keyword) {
  block_ = BlockState::kDroppedMessage;  // until the header is complete
  Message message;
  uint32_t dbc_id = 0;
  if (!ExpectUint32(&dbc_id, "a message id")) return false;
  if (!ExpectIdentifier(&message.name, "a message name") || !ExpectPunct(':')) return false;
  const Token length_token = Peek();
  uint32_t length = 0;
  if (!ExpectUint32(&length, "a message length in bytes")) return false;
  if (length > 64) {
    Warn(length_token.line, length_token.column,
         "expected a message length of 0..64 bytes, found " + std::string(length_token.text));
    return false;
  }
  message.length = length;
  if (!Peek().line_start && Peek().kind == TokenKind::kIdentifier) {
    message.transmitter = Next().text;
    if (message.transmitter == kNoNode) message.transmitter.clear();
  }
  if (dbc_id == kIndependentSignalsId) return true;  // CANdb++ bookkeeping, not a frame

  message.is_extended = (dbc_id & kExtendedFlag) != 0;
  message.id = dbc_id & ~kExtendedFlag;
  const uint32_t max_id = message.is_extended ? 0x1FFFFFFFu : 0x7FFu;
  if (message.id > max_id) {
    Warn(keyword.line, keyword.column,
         "message " + message.name + " has id " + HexId(message.id) + ", above the " +
             (message.is_extended ? "29" : "11") + "-bit range");
  }
  index_by_dbc_id_.emplace(dbc_id, messages_.size());
  messages_.push_back(std::move(message));
  sources_.push_back(MessageSource{dbc_id, keyword.line, keyword.column, {}});
  block_ = BlockState::kMessage;
  return true;
}

// SG_ name [M|mN|mNM] : start|length@order sign (factor,offset) [min|max] "unit" receivers
bool Parser::ParseSignal(const Token& keyword) {
  if (block_ == BlockState::kDroppedMessage) {  // its message was already reported
    while (!AtStatementStart()) Next();
    return true;
  }
  if (block_ == BlockState::kNone) {
    Warn(keyword.line, keyword.column, "SG_ outside a BO_ message block");
    return false;
  }
  if (Peek().kind == TokenKind::kSignal) {  // read by the lexer already
    Signal& lexed = signals_lexed_[Next().index];
    std::vector<Signal>& signals = messages_.back().signals;
    if (signals.empty()) signals.reserve(8);  // spares the first three regrowths of most messages
    signals.push_back(std::move(lexed));
    sources_.back().signal_lines.push_back(keyword.line);
    return true;
  }
  Signal s;
  if (!ExpectIdentifier(&s.name, "a signal name")) return false;
  if (!PeekPunct(':')) {
    const Token& mux = Peek();
    const std::string_view m = mux.text;
    bool ok = mux.kind == TokenKind::kIdentifier && !mux.line_start;
    if (ok && m == "M") {
      s.mux_role = MuxRole::kMultiplexor;
    } else if (ok && m.size() >= 2 && m[0] == 'm') {
      const bool nested = m.back() == 'M';
      const std::string_view digits = std::string_view(m).substr(1, m.size() - 1 - (nested ? 1 : 0));
      const auto [p, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), s.mux_value);
      ok = !digits.empty() && ec == std::errc() && p == digits.data() + digits.size();
      s.mux_role = nested ? MuxRole::kMultiplexedMultiplexor : MuxRole::kMultiplexed;
    } else {
      ok = false;
    }
    if (!ok) return Fail("':' or a multiplexer indicator (M, mN or mNM)");
    Next();
  }
  if (!ExpectPunct(':')) return false;
  const Token start_token = Peek();
  if (!ExpectUint32(&s.start_bit, "a start bit") || !ExpectPunct('|')) return false;
  const Token length_token = Peek();
  if (!ExpectUint32(&s.length, "a signal length") || !ExpectPunct('@')) return false;
  if (Peek().kind != TokenKind::kNumber || (Peek().text != "0" && Peek().text != "1")) {
    return Fail("byte order 0 (Motorola) or 1 (Intel)");
  }
  s.byte_order = Next().text == "1" ? ByteOrder::kLittleEndian : ByteOrder::kBigEndian;
  if (PeekPunct('+') || PeekPunct('-')) {
    s.is_signed = Next().text == "-";
  } else {
    return Fail("'+' (unsigned) or '-' (signed)");
  }
  if (!ExpectPunct('(') || !ExpectDouble(&s.factor, "a factor") || !ExpectPunct(',') ||
      !ExpectDouble(&s.offset, "an offset") || !ExpectPunct(')')) {
    return false;
  }
  if (!ExpectPunct('[') || !ExpectDouble(&s.minimum, "a minimum") || !ExpectPunct('|') ||
      !ExpectDouble(&s.maximum, "a maximum") || !ExpectPunct(']')) {
    return false;
  }
  if (!ExpectString(&s.unit, "a unit string")) return false;
  // Receivers: names separated by commas or spaces, up to the end of the line.
  while (!Peek().line_start) {
    if (AcceptPunct(',')) continue;
    if (Peek().kind != TokenKind::kIdentifier) return Fail("a receiver node name");
    std::string receiver(Next().text);
    if (receiver != kNoNode) s.receivers.push_back(std::move(receiver));
  }
  if (s.length == 0 || s.length > 64) {
    Warn(length_token.line, length_token.column,
         "expected a signal length of 1..64 bits, found " + std::string(length_token.text));
    return false;
  }
  if (s.start_bit >= 512) {
    Warn(start_token.line, start_token.column, "expected a start bit below 512, found " + std::string(start_token.text));
    return false;
  }
  messages_.back().signals.push_back(std::move(s));
  sources_.back().signal_lines.push_back(keyword.line);
  return true;
}

// CM_ [BU_ node | BO_ id | SG_ id name | EV_ name] "text";
bool Parser::ParseComment() {
  const Token at = Peek();
  if (PeekIdentifier("BU_") || PeekIdentifier("EV_")) {
    Next();
    std::string name;
    if (!ExpectIdentifier(&name, "a node or environment variable name")) return false;
  } else if (PeekIdentifier("BO_") || PeekIdentifier("SG_")) {
    const bool is_signal = Next().text == "SG_";
    uint32_t dbc_id = 0;
    std::string name;
    if (!ExpectUint32(&dbc_id, "a message id")) return false;
    if (is_signal && !ExpectIdentifier(&name, "a signal name")) return false;
    std::string text;
    if (!ExpectString(&text, "a comment string") || !ExpectPunct(';')) return false;
    if (is_signal) {
      if (Signal* s = SignalOrWarn(at, dbc_id, name)) s->comment = std::move(text);
    } else if (Message* m = MessageOrWarn(at, dbc_id)) {
      m->comment = std::move(text);
    }
    return true;
  } else if (Peek().kind != TokenKind::kString) {
    return Fail("a comment string or BU_, BO_, SG_ or EV_");
  }
  std::string text;  // node, environment variable and database comments are not kept
  if (!ExpectString(&text, "a comment string") || !ExpectPunct(';')) return false;
  return true;
}

// BA_DEF_ [BU_|BO_|SG_|EV_] "name" INT min max | HEX min max | FLOAT min max | STRING | ENUM "a","b";
bool Parser::ParseAttributeDefinition() {
  if (PeekIdentifier("BU_") || PeekIdentifier("BO_") || PeekIdentifier("SG_") || PeekIdentifier("EV_")) {
    Next();
  }
  std::string name;
  std::string type;
  if (!ExpectString(&name, "an attribute name") || !ExpectIdentifier(&type, "an attribute type")) {
    return false;
  }
  AttributeDefinition def;
  if (type == "INT" || type == "HEX" || type == "FLOAT") {
    def.type = type == "INT" ? AttributeType::kInt : type == "HEX" ? AttributeType::kHex : AttributeType::kFloat;
    double min = 0.0;
    double max = 0.0;
    if (!ExpectDouble(&min, "a minimum") || !ExpectDouble(&max, "a maximum")) return false;
  } else if (type == "STRING") {
    def.type = AttributeType::kString;
  } else if (type == "ENUM") {
    def.type = AttributeType::kEnum;
    while (!PeekPunct(';')) {
      if (AcceptPunct(',')) continue;
      std::string label;
      if (!ExpectString(&label, "an enum label or ';'")) return false;
      def.enum_labels.push_back(std::move(label));
    }
  } else {
    pos_--;
    return Fail("INT, HEX, FLOAT, STRING or ENUM");
  }
  if (!ExpectPunct(';')) return false;
  auto it = attribute_definitions_.find(name);
  if (it != attribute_definitions_.end()) def.default_value = it->second.default_value;
  attribute_definitions_[name] = std::move(def);
  return true;
}

// BA_DEF_DEF_ "name" value;
bool Parser::ParseAttributeDefault() {
  std::string name;
  if (!ExpectString(&name, "an attribute name")) return false;
  const Token value = Peek();
  if (value.kind != TokenKind::kString && value.kind != TokenKind::kNumber) return Fail("a default value");
  Next();
  if (!ExpectPunct(';')) return false;
  attribute_definitions_[name].default_value = ConvertAttribute(name, value);
  return true;
}

// BA_ "name" [BU_ node | BO_ id | SG_ id signal | EV_ name] value;
bool Parser::ParseAttribute() {
  const Token at = Peek();
  std::string name;
  if (!ExpectString(&name, "an attribute name")) return false;
  enum { kNetwork, kNode, kMessage, kSignal } object = kNetwork;
  uint32_t dbc_id = 0;
  std::string object_name;
  if (PeekIdentifier("BU_") || PeekIdentifier("EV_")) {
    Next();
    object = kNode;
    if (!ExpectIdentifier(&object_name, "a node or environment variable name")) return false;
  } else if (PeekIdentifier("BO_") || PeekIdentifier("SG_")) {
    object = Next().text == "BO_" ? kMessage : kSignal;
    if (!ExpectUint32(&dbc_id, "a message id")) return false;
    if (object == kSignal && !ExpectIdentifier(&object_name, "a signal name")) return false;
  }
  const Token value = Peek();
  if (value.kind != TokenKind::kString && value.kind != TokenKind::kNumber) {
    return Fail("an attribute value");
  }
  Next();
  if (!ExpectPunct(';')) return false;
  if (object == kMessage) {
    if (Message* m = MessageOrWarn(at, dbc_id)) ApplyMessageAttribute(m, name, ConvertAttribute(name, value));
  } else if (object == kSignal) {
    if (Signal* s = SignalOrWarn(at, dbc_id, object_name)) s->attributes[name] = ConvertAttribute(name, value);
  }
  return true;
}

// VAL_ id signal (value "text")* ;   or   VAL_ env_var (value "text")* ;
bool Parser::ParseValueDescriptions() {
  const Token at = Peek();
  const bool for_signal = Peek().kind == TokenKind::kNumber;
  uint32_t dbc_id = 0;
  std::string name;
  if (for_signal && !ExpectUint32(&dbc_id, "a message id")) return false;
  if (!ExpectIdentifier(&name, for_signal ? "a signal name" : "a message id or environment variable")) {
    return false;
  }
  std::map<int64_t, std::string> descriptions;
  while (!PeekPunct(';')) {
    int64_t key = 0;
    std::string text;
    if (!ExpectInt(&key, "a value or ';'") || !ExpectString(&text, "a value description")) return false;
    descriptions[key] = std::move(text);
  }
  Next();
  if (for_signal) {
    if (Signal* s = SignalOrWarn(at, dbc_id, name)) s->value_descriptions = std::move(descriptions);
  }
  return true;
}

// SIG_VALTYPE_ id signal : type;   (0 integer, 1 float32, 2 float64)
bool Parser::ParseSignalValueType() {
  const Token at = Peek();
  uint32_t dbc_id = 0;
  std::string name;
  if (!ExpectUint32(&dbc_id, "a message id") || !ExpectIdentifier(&name, "a signal name")) return false;
  AcceptPunct(':');
  const Token type_token = Peek();
  int64_t type = 0;
  if (!ExpectInt(&type, "a value type 0, 1 or 2") || !ExpectPunct(';')) return false;
  Signal* s = SignalOrWarn(at, dbc_id, name);
  if (s == nullptr) return true;
  if (type == 0) {
    s->value_type = ValueType::kInteger;
  } else if ((type == 1 && s->length == 32) || (type == 2 && s->length == 64)) {
    s->value_type = type == 1 ? ValueType::kFloat32 : ValueType::kFloat64;
  } else {
    Warn(type_token.line, type_token.column,
         "value type " + std::string(type_token.text) + " does not fit the " + std::to_string(s->length) +
             "-bit signal " + name + "; kept as integer");
  }
  return true;
}

// SG_MUL_VAL_ id signal multiplexor low-high[, low-high]* ;
bool Parser::ParseExtendedMultiplexing() {
  const Token at = Peek();
  uint32_t dbc_id = 0;
  std::string name;
  std::string multiplexor;
  if (!ExpectUint32(&dbc_id, "a message id") || !ExpectIdentifier(&name, "a signal name") ||
      !ExpectIdentifier(&multiplexor, "a multiplexor signal name")) {
    return false;
  }
  std::vector<std::pair<int64_t, int64_t>> ranges;
  while (!PeekPunct(';')) {
    if (AcceptPunct(',')) continue;
    int64_t low = 0;
    int64_t high = 0;
    if (!ExpectInt(&low, "a multiplexor value range")) return false;
    // "0-0" lexes as 0 and -0; "0 - 0" as 0, '-', 0.
    if (AcceptPunct('-')) {
      if (!ExpectInt(&high, "the end of the range")) return false;
    } else if (Peek().kind == TokenKind::kNumber && Peek().text[0] == '-') {
      if (!ExpectInt(&high, "the end of the range")) return false;
      high = -high;
    } else {
      return Fail("'-' and the end of the range");
    }
    ranges.emplace_back(low, high);
  }
  Next();
  Signal* s = SignalOrWarn(at, dbc_id, name);
  if (s == nullptr) return true;
  if (SignalOf(MessageByDbcId(dbc_id), multiplexor) == nullptr) {
    Warn(at.line, at.column, "SG_MUL_VAL_ names an unknown multiplexor " + multiplexor + " for " + name);
    return true;
  }
  s->multiplexor = multiplexor;
  s->mux_ranges.clear();
  for (const auto& [low, high] : ranges) {
    if (low < 0 || high < low) {
      Warn(at.line, at.column, "SG_MUL_VAL_ range " + std::to_string(low) + "-" + std::to_string(high) + " of " +
                                   name + " is empty or negative; ignored");
      continue;
    }
    s->mux_ranges.emplace_back(static_cast<uint64_t>(low), static_cast<uint64_t>(high));
  }
  if (s->mux_ranges.size() == 1 && s->mux_ranges[0].first == s->mux_ranges[0].second) {
    s->mux_value = s->mux_ranges[0].first;
    s->mux_ranges.clear();  // one value: the same as mN
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Lookups and attributes

Message* Parser::MessageByDbcId(uint32_t dbc_id) {
  auto it = index_by_dbc_id_.find(dbc_id);
  return it == index_by_dbc_id_.end() ? nullptr : &messages_[it->second];
}

Signal* Parser::SignalOf(Message* message, std::string_view signal_name) {
  if (message == nullptr) return nullptr;
  const auto at = static_cast<size_t>(message - messages_.data());
  assert(at < messages_.size());
  if (signal_index_.size() < messages_.size()) signal_index_.resize(messages_.size());
  SignalIndex& index = signal_index_[at];
  if (index.indexed > message->signals.size()) index = SignalIndex{};  // signals were removed
  for (; index.indexed < message->signals.size(); ++index.indexed) {
    index.by_name.emplace(message->signals[index.indexed].name, index.indexed);  // keeps the first
  }
  auto it = index.by_name.find(std::string(signal_name));
  return it == index.by_name.end() ? nullptr : &message->signals[it->second];
}

Message* Parser::MessageOrWarn(const Token& at, uint32_t dbc_id) {
  Message* m = MessageByDbcId(dbc_id);
  if (m == nullptr && dbc_id != kIndependentSignalsId) {
    Warn(at.line, at.column, "unknown message id " + std::to_string(dbc_id));
  }
  return m;
}

Signal* Parser::SignalOrWarn(const Token& at, uint32_t dbc_id, std::string_view signal_name) {
  Message* m = MessageOrWarn(at, dbc_id);
  if (m == nullptr) return nullptr;
  Signal* s = SignalOf(m, signal_name);
  if (s == nullptr) {
    Warn(at.line, at.column, "message " + m->name + " has no signal " + std::string(signal_name));
  }
  return s;
}

// Typed per the BA_DEF_ if there is one: INT/HEX -> int64, FLOAT -> double, STRING -> string,
// ENUM -> the label (index out of range stays an int64). Without a definition, by its look.
AttributeValue Parser::ConvertAttribute(const std::string& name, const Token& value) const {
  auto it = attribute_definitions_.find(name);
  const AttributeDefinition* def = it == attribute_definitions_.end() ? nullptr : &it->second;
  if (value.kind == TokenKind::kString) return std::string(value.text);
  int64_t i = 0;
  double d = 0.0;
  const bool is_int = ParseIntText(value.text, &i);
  ParseDoubleText(value.text, &d);
  if (def == nullptr) {
    if (is_int) return i;
    return d;
  }
  switch (def->type) {
    case AttributeType::kInt:
    case AttributeType::kHex:
      if (is_int) return i;
      if (std::fabs(d) < 9.2e18) return static_cast<int64_t>(std::llround(d));
      return d;  // beyond int64 (seen as INT bounds, e.g. 1.84467440737096E+019)
    case AttributeType::kFloat:
      return d;
    case AttributeType::kString:
      return std::string(value.text);
    case AttributeType::kEnum:
      if (is_int && i >= 0 && static_cast<size_t>(i) < def->enum_labels.size()) {
        return def->enum_labels[static_cast<size_t>(i)];
      }
      if (is_int) return i;
      return d;
  }
  return std::string(value.text);
}

namespace {

bool IsFdFrameFormat(const AttributeValue& value) {
  if (const auto* label = std::get_if<std::string>(&value)) return label->find("CAN_FD") != std::string::npos;
  if (const auto* index = std::get_if<int64_t>(&value)) return *index == 14 || *index == 15;
  return false;
}

std::optional<double> AsNumber(const AttributeValue& value) {
  if (const auto* i = std::get_if<int64_t>(&value)) return static_cast<double>(*i);
  if (const auto* d = std::get_if<double>(&value)) return *d;
  return std::nullopt;
}

}  // namespace

void Parser::ApplyMessageAttribute(Message* message, const std::string& name, const AttributeValue& value) {
  message->attributes[name] = value;
  if (name == "GenMsgCycleTime") {
    message->cycle_time_ms = AsNumber(value);
  } else if (name == "VFrameFormat") {
    message->is_fd = IsFdFrameFormat(value);
  }
}

// ---------------------------------------------------------------------------------------------
// Post-load

void Parser::Finish() {
  // Defaults of the attributes that have a Message field.
  auto cycle = attribute_definitions_.find("GenMsgCycleTime");
  auto format = attribute_definitions_.find("VFrameFormat");
  for (Message& m : messages_) {
    if (cycle != attribute_definitions_.end() && cycle->second.default_value &&
        m.attributes.count("GenMsgCycleTime") == 0) {
      const std::optional<double> ms = AsNumber(*cycle->second.default_value);
      if (ms && *ms > 0.0) m.cycle_time_ms = ms;
    }
    if (format != attribute_definitions_.end() && format->second.default_value &&
        m.attributes.count("VFrameFormat") == 0) {
      m.is_fd = IsFdFrameFormat(*format->second.default_value);
    }
  }

  // Simple multiplexing: mN signals are selected by the message's M signal.
  for (size_t i = 0; i < messages_.size(); ++i) {
    Message& m = messages_[i];
    const Signal* root = nullptr;
    for (const Signal& s : m.signals) {
      if (s.mux_role == MuxRole::kMultiplexor) {
        root = &s;
        break;
      }
    }
    for (size_t k = 0; k < m.signals.size(); ++k) {
      Signal& s = m.signals[k];
      const bool multiplexed =
          s.mux_role == MuxRole::kMultiplexed || s.mux_role == MuxRole::kMultiplexedMultiplexor;
      if (!multiplexed || !s.multiplexor.empty()) continue;
      if (root != nullptr) {
        s.multiplexor = root->name;
      } else {
        Warn(sources_[i].signal_lines[k], 1,
             "multiplexed signal " + s.name + " of message " + m.name + " has no multiplexor (M) signal");
      }
    }
  }

  CheckMessages();

  std::stable_sort(diagnostics_.begin(), diagnostics_.end(), [](const Diagnostic& a, const Diagnostic& b) {
    return std::pair(a.line, a.column) < std::pair(b.line, b.column);
  });
}

namespace {

// The 512 bits of a 64-byte payload as eight words: a signal's bits are set a byte at a time
// (std::bitset can only shift whole masks for that).
struct BitMask {
  std::array<uint64_t, 8> words{};

  void SetByte(uint64_t byte, uint64_t bits) { words[byte / 8] |= bits << (byte % 8 * 8); }
  bool Intersects(const BitMask& o) const {
    uint64_t any = 0;
    for (size_t k = 0; k < 8; ++k) any |= words[k] & o.words[k];
    return any != 0;
  }
  // The first set bit at or after `from`, 512 if none.
  size_t FindFrom(size_t from) const {
    for (size_t k = from / 64; k < 8; ++k) {
      const uint64_t w = from / 64 == k ? words[k] & (~uint64_t{0} << (from % 64)) : words[k];
      if (w != 0) return k * 64 + static_cast<size_t>(std::countr_zero(w));
    }
    return 512;
  }
  size_t FirstCommon(const BitMask& o) const {
    for (size_t k = 0; k < 8; ++k) {
      if (const uint64_t w = words[k] & o.words[k]; w != 0) return k * 64 + static_cast<size_t>(std::countr_zero(w));
    }
    return 512;
  }
};

// The payload bits a signal uses (those below 512), and a mask of its bytes (bit b: byte b),
// a byte at a time: Intel bits are a run from the start bit, Motorola bits a run in the order that
// counts from byte 0's MSB (bit 8 * byte + 7 - bit % 8).
BitMask SignalBits(const Signal& s, uint64_t* bytes) {
  BitMask mask;
  *bytes = 0;
  const bool intel = s.byte_order == ByteOrder::kLittleEndian;
  const uint64_t lo = intel ? s.start_bit : uint64_t{s.start_bit / 8} * 8 + (7 - s.start_bit % 8);
  const uint64_t hi = std::min<uint64_t>(lo + s.length, 512);
  for (uint64_t b = lo / 8; b * 8 < hi; ++b) {
    const uint64_t from = std::max(lo, b * 8) % 8;
    const uint64_t to = (std::min(hi, b * 8 + 8) - 1) % 8;  // inclusive
    // Intel: bits from..to of the byte; Motorola: the same run counted from the MSB.
    const uint64_t low_bit = intel ? from : 7 - to;
    const uint64_t bits = ((uint64_t{2} << (to - from)) - 1) << low_bit;
    mask.SetByte(b, bits);
    *bytes |= uint64_t{1} << b;
  }
  return mask;
}

// A message's signals by name, sorted, for lookups without a hash map per message: `Find` gives
// the first signal of a name (n if none).
class SignalNames {
 public:
  explicit SignalNames(const Message& m) : n_(m.signals.size()) {
    sorted_.reserve(n_);
    for (size_t k = 0; k < n_; ++k) sorted_.emplace_back(m.signals[k].name, k);
    std::sort(sorted_.begin(), sorted_.end());
  }
  size_t Find(std::string_view name) const {
    auto it = std::lower_bound(sorted_.begin(), sorted_.end(), name,
                               [](const auto& e, std::string_view v) { return e.first < v; });
    return it != sorted_.end() && it->first == name ? it->second : n_;
  }
  // first[k]: the index of the first signal named as signal k.
  std::vector<size_t> FirstOfName() const {
    std::vector<size_t> first(n_);
    for (size_t a = 0; a < sorted_.size(); ++a) {
      first[sorted_[a].second] = a > 0 && sorted_[a - 1].first == sorted_[a].first ? first[sorted_[a - 1].second]
                                                                                   : sorted_[a].second;
    }
    return first;
  }

 private:
  size_t n_;
  std::vector<std::pair<std::string_view, size_t>> sorted_;
};

// The (multiplexor, selected signal) pairs that must hold for `s` to be present, innermost first.
std::vector<std::pair<std::string_view, const Signal*>> MuxConditions(const Message& m, const Signal& s,
                                                                      const SignalNames& names) {
  std::vector<std::pair<std::string_view, const Signal*>> conditions;
  const Signal* current = &s;
  while (current != nullptr && !current->multiplexor.empty() && conditions.size() < m.signals.size()) {
    conditions.emplace_back(current->multiplexor, current);
    const size_t at = names.Find(current->multiplexor);
    current = at == m.signals.size() ? nullptr : &m.signals[at];
  }
  return conditions;
}

std::vector<std::pair<uint64_t, uint64_t>> SelectingRanges(const Signal& s) {
  if (!s.mux_ranges.empty()) return s.mux_ranges;
  return {{s.mux_value, s.mux_value}};
}

// True if no multiplexor value selects both `a` and `b`.
bool DisjointSelection(const Signal& a, const Signal& b) {
  for (const auto& [la, ha] : SelectingRanges(a)) {
    for (const auto& [lb, hb] : SelectingRanges(b)) {
      if (la <= hb && lb <= ha) return false;
    }
  }
  return true;
}

using Conditions = std::vector<std::pair<std::string_view, const Signal*>>;

// True if the two signals with these conditions can never be present in the same frame.
bool MutuallyExclusive(const Conditions& ca, const Conditions& cb) {
  for (const auto& [mux_a, selected_a] : ca) {
    for (const auto& [mux_b, selected_b] : cb) {
      if (mux_a == mux_b && DisjointSelection(*selected_a, *selected_b)) return true;
    }
  }
  return false;
}

// Overlaps of a message with many signals (a multiplexor with hundreds of values) without
// comparing every pair: the signals are bucketed by the bits they use, and at each bit, signals
// selected by one value of the same multiplexor are compared only with each other (two values of
// one multiplexor never share a frame). The rest, signals without a multiplexor or selected by
// ranges, are compared with every signal at that bit, so the cost is O(n) plus the overlaps found
// (and the pairs of rarer extended multiplexing).
void FindOverlapsByBit(const Message& m, const std::vector<BitMask>& masks, const std::vector<Conditions>& conditions,
                       const SignalNames& names, std::vector<std::pair<size_t, size_t>>* out) {
  const size_t n = m.signals.size();
  std::vector<std::pair<size_t, size_t>>& overlaps = *out;
  std::array<std::vector<size_t>, 512> at_bit;
  for (size_t k = 0; k < n; ++k) {
    for (size_t b = masks[k].FindFrom(0); b < 512; b = masks[k].FindFrom(b + 1)) at_bit[b].push_back(k);
  }
  auto consider = [&](size_t a, size_t b, size_t bit) {
    const size_t j = std::min(a, b);
    const size_t k = std::max(a, b);
    if (m.signals[j].name == m.signals[k].name) return;        // reported as a duplicate
    if (masks[j].FirstCommon(masks[k]) != bit) return;          // counted at their lowest common bit
    if (!MutuallyExclusive(conditions[j], conditions[k])) overlaps.emplace_back(k, j);
  };
  struct Selected {
    size_t mux = 0;  // index of the innermost multiplexor, n if it has none
    uint64_t value = 0;
    size_t k = 0;
    bool operator<(const Selected& o) const { return std::tie(mux, value, k) < std::tie(o.mux, o.value, o.k); }
  };
  std::vector<Selected> selected;
  std::vector<size_t> others;
  std::vector<size_t> mux_end;
  for (size_t bit = 0; bit < 512; ++bit) {
    const std::vector<size_t>& here = at_bit[bit];
    if (here.size() < 2) continue;
    // Signals selected by one value of their innermost multiplexor, sorted into runs of one
    // (multiplexor, value); the rest in `others`.
    selected.clear();
    others.clear();
    for (size_t k : here) {
      const Signal& s = m.signals[k];
      if (!conditions[k].empty() && s.mux_ranges.empty()) {
        selected.push_back({names.Find(conditions[k].front().first), s.mux_value, k});
      } else {
        others.push_back(k);
      }
    }
    std::sort(selected.begin(), selected.end());
    for (size_t a = 0; a < others.size(); ++a) {
      for (size_t b = a + 1; b < others.size(); ++b) consider(others[a], others[b], bit);
      for (const Selected& s : selected) consider(others[a], s.k, bit);
    }
    // mux_end[a]: one past the last entry of selected[a]'s multiplexor.
    mux_end.resize(selected.size());
    for (size_t a = selected.size(); a-- > 0;) {
      mux_end[a] = a + 1 < selected.size() && selected[a + 1].mux == selected[a].mux ? mux_end[a + 1] : a + 1;
    }
    for (size_t a = 0; a < selected.size(); ++a) {
      // the same selection: may overlap
      for (size_t b = a + 1; b < mux_end[a] && selected[b].value == selected[a].value; ++b) {
        consider(selected[a].k, selected[b].k, bit);
      }
      // other values of the same multiplexor never share a frame: skipped. Another multiplexor
      // (nested multiplexing): every pair.
      for (size_t b = mux_end[a]; b < selected.size(); ++b) consider(selected[a].k, selected[b].k, bit);
    }
  }
}

}  // namespace

// Duplicate ids and names, against the first message that has them: O(n) with hash maps (the
// pairwise comparison took 49 s on 20k multiplexed signals, issue 18).
void Parser::CheckMessages() {
  std::unordered_map<uint64_t, size_t> first_with_id;
  std::unordered_map<std::string_view, size_t> first_with_name;
  for (size_t i = 0; i < messages_.size(); ++i) {
    const Message& m = messages_[i];
    const uint64_t key = (static_cast<uint64_t>(m.is_extended) << 32) | m.id;
    if (auto [it, inserted] = first_with_id.emplace(key, i); !inserted) {
      Warn(sources_[i].line, sources_[i].column,
           "message " + m.name + " has the same id " + HexId(m.id) + " as message " + messages_[it->second].name +
               " (line " + std::to_string(sources_[it->second].line) + ")");
    }
    if (auto [it, inserted] = first_with_name.emplace(m.name, i); !inserted) {
      Warn(sources_[i].line, sources_[i].column,
           "duplicate message name " + m.name + " (first at line " + std::to_string(sources_[it->second].line) + ")");
    }
    CheckSignals(i);
  }
}

// Fit, multiplexor names, duplicate names and overlaps of one message's signals.
void Parser::CheckSignals(size_t index) {
  const Message& m = messages_[index];
  const MessageSource& source = sources_[index];
  const size_t n = m.signals.size();

  const SignalNames names(m);
  const std::vector<size_t> first_of_name = names.FirstOfName();

  std::vector<BitMask> masks(n);
  std::vector<uint64_t> bytes(n);  // bit b: the signal uses payload byte b
  std::vector<Conditions> conditions(n);
  for (size_t k = 0; k < n; ++k) {
    masks[k] = SignalBits(m.signals[k], &bytes[k]);
    if (!m.signals[k].multiplexor.empty()) conditions[k] = MuxConditions(m, m.signals[k], names);
  }

  // (k, j) with j < k: k duplicates j's name (j is the first of it), or k overlaps j.
  std::vector<std::pair<size_t, size_t>> overlaps;
  if (n <= 64) {
    // A usual message: every pair, most rejected by the bytes they use.
    for (size_t k = 1; k < n; ++k) {
      for (size_t j = 0; j < k; ++j) {
        if ((bytes[j] & bytes[k]) == 0 || m.signals[j].name == m.signals[k].name) continue;
        if (!masks[j].Intersects(masks[k])) continue;
        if (!MutuallyExclusive(conditions[j], conditions[k])) overlaps.emplace_back(k, j);
      }
    }
  } else {
    FindOverlapsByBit(m, masks, conditions, names, &overlaps);
  }
  std::sort(overlaps.begin(), overlaps.end());

  size_t next_overlap = 0;
  for (size_t k = 0; k < n; ++k) {
    const Signal& s = m.signals[k];
    const int signal_line = source.signal_lines[k];
    if (!SignalFits(s, m.length)) {
      Warn(signal_line, 1,
           "signal " + s.name + " (start bit " + std::to_string(s.start_bit) + ", " + std::to_string(s.length) +
               " bits) does not fit in the " + std::to_string(m.length) + "-byte message " + m.name);
    }
    if (!s.multiplexor.empty()) {
      const size_t at = names.Find(s.multiplexor);
      const Signal* mux = at == n ? nullptr : &m.signals[at];
      if (mux == nullptr || mux == &s ||
          (mux->mux_role != MuxRole::kMultiplexor && mux->mux_role != MuxRole::kMultiplexedMultiplexor)) {
        Warn(signal_line, 1,
             "multiplexed signal " + s.name + " of message " + m.name + " names " + s.multiplexor +
                 ", which is not a multiplexor signal");
      }
    }
    if (first_of_name[k] != k) Warn(signal_line, 1, "duplicate signal name " + s.name + " in message " + m.name);
    for (; next_overlap < overlaps.size() && overlaps[next_overlap].first == k; ++next_overlap) {
      const Signal& other = m.signals[overlaps[next_overlap].second];
      Warn(signal_line, 1, "signal " + s.name + " overlaps signal " + other.name + " in message " + m.name);
    }
  }
}

}  // namespace rimodo::dbc
