// The RIB tokenizer (RISpec 3.2 appendix C.2): turns ASCII RIB, binary RIB or a mix of both into
// request names, numbers, strings, '[' / ']' and binary float arrays, each with a 1-based line
// and column. It reads either a buffer in memory or a ByteStream through a bounded ByteWindow
// (window.h), which it refills only between tokens: a token that reaches the window's end may be
// cut off, so it is lexed again from its first byte once the window holds more (the window grows
// for a token longer than itself), and the tokens, values, errors and locations are those of the
// whole buffer. Hand-written for speed: numbers go through Clinger's fast path or
// std::from_chars and no token allocates (string and name views point into the window or into a
// scratch buffer that the next token reuses). Lexical errors come back as `error` tokens holding
// the message; the parser reports them, since only it knows which request they belong to.
// One Lexer per input; not thread-safe.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "reyes/rib/window.h"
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
    /// Reads `source` (which must outlive the lexer) through a window of `window` bytes.
    Lexer(ByteStream& source, std::shared_ptr<const std::string> file,
          size_t window = ByteWindow::k_default_size);

    /// Reads the next token.
    const Token& next();
    const Token& current() const { return m_token; }

    SourceLoc loc(const Token& token) const { return {m_file, token.line, token.column}; }
    /// Bytes from the current position to the next ']' byte (or to the end of the input), for
    /// sizing arrays before they are read, when the window holds that byte (or the end); then
    /// `*exact` is set true. Otherwise the bytes left in the window, a lower bound, and `*exact`
    /// false. Amortised O(1) per call.
    size_t bytes_before_bracket(bool* exact = nullptr) const;
    /// Bytes consumed so far (from the start of the input).
    size_t offset() const {
        return (m_window ? m_window->offset() : 0) + static_cast<size_t>(m_p - m_begin);
    }
    /// The location just after the last byte read (for "ends early" messages).
    SourceLoc here() const;
    const std::shared_ptr<const std::string>& file() const { return m_file; }

  private:
    void skip_space_and_comments();
    void lex_ascii(char c);
    void lex_number();
    void lex_string();
    void lex_binary();
    void error(int line, int column, std::string message);
    bool refill(const char* keep);
    void new_line(const char* start) {
        ++m_line;
        m_line_start = start;
        m_column_bias = 0;
    }
    int column_of(const char* p) const {
        return static_cast<int>(p - m_line_start) + 1 + m_column_bias;
    }

    std::unique_ptr<ByteWindow> m_window;  // null for a buffer in memory
    const char* m_begin;
    const char* m_p;
    const char* m_end;
    const char* m_line_start;  // the line's first byte, or the window's when it began before it
    int m_column_bias = 0;     // bytes of the current line dropped from the window
    bool m_in_comment = false;  // a comment runs past the window's end
    mutable const char* m_bracket_from = nullptr;  // bytes_before_bracket searched from here
    mutable const char* m_bracket = nullptr;       // ... and found the next ']' here (or end)
    mutable bool m_bracket_exact = false;          // ... or the end of the input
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
