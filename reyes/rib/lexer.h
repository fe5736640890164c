// The RIB tokenizer (RISpec 3.2 appendix C.2): turns a memory buffer holding ASCII RIB, binary
// RIB or a mix of both into request names, numbers, strings, '[' / ']' and binary float arrays,
// each with a 1-based line and column. Hand-written over the buffer for speed: numbers go through
// std::from_chars and no token allocates (string and name views point into the buffer or into a
// scratch buffer that the next token reuses). Lexical errors come back as `error` tokens holding
// the message; the parser reports them, since only it knows which request they belong to.
// One Lexer per buffer; not thread-safe.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "reyes/util/diagnostics.h"

namespace tress::rib {

enum class TokenType { end, name, number, string, array_begin, array_end, float_array, error };

struct Token {
    TokenType type = TokenType::end;
    std::string_view text;  ///< name or string contents, or the message of an error token;
                            ///< valid until the next token
    double number = 0.0;    ///< for numbers
    bool integer = false;   ///< a number written without '.' or exponent (or a binary integer)
    const float* floats = nullptr;  ///< binary float array, valid until the next token
    size_t float_count = 0;
    int line = 1;    ///< 1-based
    int column = 1;  ///< 1-based, in bytes from the start of the line (a tab is one column)
};

/// A short description of a token for messages: `number 3`, `string "x"`, `request Sphere`.
std::string describe(const Token& token);

class Lexer {
  public:
    /// `data` must outlive the lexer. `file` names the source in diagnostics.
    Lexer(std::string_view data, std::shared_ptr<const std::string> file);

    /// Reads the next token.
    const Token& next();
    const Token& current() const { return m_token; }

    SourceLoc loc(const Token& token) const { return {m_file, token.line, token.column}; }
    /// Bytes from the current position to the next ']' byte (or to the end), for sizing arrays
    /// before they are read; amortised O(1) per call.
    size_t bytes_before_bracket() const;
    /// Bytes consumed so far.
    size_t offset() const { return static_cast<size_t>(m_p - m_begin); }
    /// The location just after the last byte read (for "ends early" messages).
    SourceLoc here() const;
    const std::shared_ptr<const std::string>& file() const { return m_file; }

  private:
    void skip_space_and_comments();
    void lex_number();
    void lex_string();
    void lex_binary();
    void error(int line, int column, std::string message);
    int column_of(const char* p) const { return static_cast<int>(p - m_line_start) + 1; }

    const char* m_begin;
    const char* m_p;
    const char* m_end;
    const char* m_line_start;
    mutable const char* m_bracket_from = nullptr;  // bytes_before_bracket searched from here
    mutable const char* m_bracket = nullptr;       // ... and found the next ']' here (or end)
    int m_line = 1;
    Token m_token;
    std::string m_scratch;                         // strings with escapes
    std::vector<float> m_floats;                   // the current binary float array
    std::array<std::string, 256> m_request_codes;  // binary 0314 definitions
    std::array<bool, 256> m_request_defined{};
    std::vector<std::string> m_strings;  // binary 0315 definitions
    std::vector<bool> m_string_defined;
    std::shared_ptr<const std::string> m_file;
    std::string m_error;  // message of the current error token
    int m_define_depth = 0;
};

}  // namespace tress::rib
