// The DBC parser behind Database::LoadFile / LoadString. Internal to rimodo_dbc.
//
// A hand-written tokenizer plus one function per statement. The parser is tolerant: a malformed
// statement is reported as a Diagnostic (file, line, column, what was expected) and skipped up to
// the next statement, so one bad line does not lose the rest of the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <unordered_map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dbc/database.h"

namespace rimodo::dbc {

// `bytes` as UTF-8: returned as is if already valid UTF-8 (minus a leading BOM), otherwise decoded
// as cp1252 (a superset of the printable latin-1 range).
std::string ToUtf8(std::string_view bytes);
bool IsValidUtf8(std::string_view bytes);

class Parser {
 public:
  // `text` must be UTF-8 (see ToUtf8); `file_name` is only used in diagnostics.
  Parser(std::string_view text, std::string file_name);

  // Parses the whole text. Never fails: problems end up in Database::warnings().
  Database Parse();

 private:
  // kSignal: the rest of a usual SG_ line, read by the lexer in one pass (LexSignalLine); its
  // Signal is signals_lexed_[index].
  enum class TokenKind : uint8_t { kIdentifier, kNumber, kString, kPunct, kSignal, kEnd };
  struct Token {
    TokenKind kind = TokenKind::kEnd;
    // Strings unquoted and unescaped. A view into the text, or into unescaped_ for a string with
    // escapes.
    std::string_view text;
    int line = 0;
    int column = 0;
    bool line_start = false;  // first token on its line
    bool keyword = false;     // an identifier that may start a statement (BO_, SG_, ...)
    int end_line = 0;         // just after the token
    int end_column = 0;
    uint32_t index = 0;       // kSignal: into signals_lexed_
  };
  enum class AttributeType { kInt, kHex, kFloat, kString, kEnum };
  struct AttributeDefinition {
    AttributeType type = AttributeType::kString;
    std::vector<std::string> enum_labels;
    std::optional<AttributeValue> default_value;
  };
  // Where a message and its signals were defined, for post-load diagnostics.
  struct MessageSource {
    uint32_t dbc_id = 0;  // id as written, with the extended flag
    int line = 0;
    int column = 0;
    std::vector<int> signal_lines;
  };
  enum class BlockState { kNone, kMessage, kDroppedMessage };

  // Tokenizer: tokens are made on demand (Peek), and dropped between statements.
  void TokenizeNext();
  void TokenizeOne();
  bool LexSignalLine(size_t at, Signal* out, size_t* end) const;
  const Token& Peek(size_t ahead = 0) {
    return pos_ + ahead < tokens_.size() ? tokens_[pos_ + ahead] : PeekSlow(ahead);
  }
  const Token& PeekSlow(size_t ahead);
  const Token& Next();
  void DropConsumedTokens();
  bool AtStatementStart();
  void SkipStatement();

  // Diagnostics. Fail() reports at the current token and returns false.
  void Warn(int line, int column, std::string message);
  bool Fail(std::string_view expected);

  // Expectations: consume a token of a kind, or Fail() naming what was expected.
  bool ExpectPunct(char c);
  bool ExpectIdentifier(std::string* out, std::string_view what);
  bool ExpectString(std::string* out, std::string_view what);
  bool ExpectDouble(double* out, std::string_view what);
  bool ExpectInt(int64_t* out, std::string_view what);
  bool ExpectUint32(uint32_t* out, std::string_view what);
  bool AcceptPunct(char c);
  bool PeekPunct(char c);
  bool PeekIdentifier(std::string_view text);

  // Statements; each returns false after reporting a syntax error.
  bool ParseStatement(std::string_view keyword);
  bool ParseVersion();
  bool ParseNewSymbols();
  bool ParseBitTiming();
  bool ParseNodes();
  bool ParseValueTable();
  bool ParseMessage(const Token& keyword);
  bool ParseSignal(const Token& keyword);
  bool ParseComment();
  bool ParseAttributeDefinition();
  bool ParseAttributeDefault();
  bool ParseAttribute();
  bool ParseValueDescriptions();
  bool ParseSignalValueType();
  bool ParseExtendedMultiplexing();
  bool SkipToSemicolon();

  // Lookups by the id as written in the file (with the extended flag).
  Message* MessageByDbcId(uint32_t dbc_id);
  Signal* SignalOf(Message* message, std::string_view signal_name);
  Message* MessageOrWarn(const Token& at, uint32_t dbc_id);
  Signal* SignalOrWarn(const Token& at, uint32_t dbc_id, std::string_view signal_name);

  AttributeValue ConvertAttribute(const std::string& name, const Token& value) const;
  void ApplyMessageAttribute(Message* message, const std::string& name, const AttributeValue& value);

  // After parsing: multiplexor names, attribute defaults, consistency checks.
  void Finish();
  void CheckMessages();
  void CheckSignals(size_t index);

  std::string_view text_;
  std::string file_;
  // tokens_[pos_] is the next token. Hold a token by value, not by reference, across a Peek or
  // Next: making more tokens may move the array.
  std::vector<Token> tokens_;
  std::deque<std::string> unescaped_;  // stable storage for strings with escapes
  size_t pos_ = 0;
  struct Lexer {
    size_t at = 0;          // next byte of text_
    size_t line_begin = 0;  // byte where the current line begins
    int line = 1;
    bool line_start = true;  // no token yet on the current line
    bool done = false;       // the kEnd token is made
  };
  Lexer lex_;
  std::vector<Signal> signals_lexed_;  // of kSignal tokens; emptied with the tokens
  std::vector<Diagnostic> diagnostics_;

  std::string version_;
  std::vector<std::string> nodes_;
  std::vector<Message> messages_;
  std::vector<MessageSource> sources_;  // parallel to messages_
  std::map<uint32_t, size_t> index_by_dbc_id_;
  // Per message (parallel to messages_): its signals by name, the first of a name, built as
  // signals are looked up so that VAL_, BA_, CM_ and SG_MUL_VAL_ lines cost O(1) each.
  struct SignalIndex {
    size_t indexed = 0;  // signals[0, indexed) are in by_name
    std::unordered_map<std::string, size_t> by_name;
  };
  std::vector<SignalIndex> signal_index_;
  std::map<std::string, AttributeDefinition, std::less<>> attribute_definitions_;
  BlockState block_ = BlockState::kNone;
};

}  // namespace rimodo::dbc
