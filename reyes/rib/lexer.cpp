// RIB tokenizer: ASCII tokens here, binary tokens decoded by binary.cpp.
#include "reyes/rib/lexer.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <cstring>
#include <limits>

#include "reyes/rib/binary.h"

namespace tress::rib {

namespace {

enum CharClass : unsigned char { k_other = 0, k_space = 1, k_delimiter = 2 };

// Whitespace (every control character and space) and the bytes that end a bare word.
constexpr std::array<unsigned char, 256> make_classes() {
    std::array<unsigned char, 256> t{};
    for (int c = 0; c <= 0x20; ++c) t[c] = k_space;
    t[0x7f] = k_space;
    for (unsigned char c : {'"', '[', ']', '#'}) t[c] = k_delimiter;
    for (int c = 0x80; c < 256; ++c) t[c] = k_delimiter;
    return t;
}
constexpr std::array<unsigned char, 256> k_classes = make_classes();

// RIB numbers become floats: anything larger would turn into infinity.
constexpr double k_float_max = std::numeric_limits<float>::max();

inline bool ends_word(char c) {
    return k_classes[static_cast<unsigned char>(c)] != k_other;
}

std::string printable(std::string_view s) {
    if (s.size() > 40) return std::string(s.substr(0, 37)) + "...";
    return std::string(s);
}

}  // namespace

std::string describe(const Token& token) {
    switch (token.type) {
        case TokenType::end:
            return "end of file";
        case TokenType::name:
            return fmt::format("request {}", printable(token.text));
        case TokenType::number:
            return fmt::format("number {}", token.number);
        case TokenType::string:
            return fmt::format("string \"{}\"", printable(token.text));
        case TokenType::array_begin:
            return "'['";
        case TokenType::array_end:
            return "']'";
        case TokenType::float_array:
            return "binary float array";
        case TokenType::error:
            return "invalid token";
    }
    return "?";
}

Lexer::Lexer(std::string_view data, std::shared_ptr<const std::string> file)
    : m_begin(data.data()),
      m_p(data.data()),
      m_end(data.data() + data.size()),
      m_line_start(data.data()),
      m_file(std::move(file)) {}

Lexer::Lexer(ByteStream& source, std::shared_ptr<const std::string> file, size_t window)
    : m_window(std::make_unique<ByteWindow>(source, window)),
      m_begin(m_window->begin()),
      m_p(m_begin),
      m_end(m_begin),
      m_line_start(m_begin),
      m_file(std::move(file)) {}

bool Lexer::refill(const char* keep) {
    if (!m_window) return false;
    // Pointers become offsets from `keep`, which moves to the window's front. A line that began
    // before it keeps its columns in the bias.
    if (m_line_start < keep) {
        m_column_bias += static_cast<int>(keep - m_line_start);
        m_line_start = keep;
    }
    const size_t p = static_cast<size_t>(m_p - keep);
    const size_t line_start = static_cast<size_t>(m_line_start - keep);
    const bool more = m_window->refill(keep);
    m_begin = m_window->begin();
    m_end = m_window->end();
    m_p = m_begin + p;
    m_line_start = m_begin + line_start;
    m_bracket = nullptr;
    return more;
}

size_t Lexer::bytes_before_bracket(bool* exact) const {
    // The last search stays valid while we are between where it started and what it found:
    // there is no ']' in between.
    if (!m_bracket || m_p < m_bracket_from || m_p > m_bracket) {
        const void* hit = std::memchr(m_p, ']', static_cast<size_t>(m_end - m_p));
        m_bracket_from = m_p;
        m_bracket = hit ? static_cast<const char*>(hit) : m_end;
        m_bracket_exact = hit || !m_window || m_window->at_end();
    }
    if (exact) *exact = m_bracket_exact;
    return static_cast<size_t>(m_bracket - m_p);
}

SourceLoc Lexer::here() const {
    return {m_file, m_line, column_of(m_p)};
}

void Lexer::error(int line, int column, std::string message) {
    m_error = std::move(message);
    m_token.type = TokenType::error;
    m_token.text = m_error;
    m_token.line = line;
    m_token.column = column;
}

// Both are on the path of every token: inlined into next().
[[gnu::always_inline]] inline void Lexer::skip_space_and_comments() {
    for (;;) {
        if (m_in_comment) {
            while (m_p < m_end && *m_p != '\n') ++m_p;
            m_in_comment = m_p == m_end;
        }
        while (m_p < m_end) {
            const char c = *m_p;
            if (c == '\n') {
                new_line(++m_p);
            } else if (k_classes[static_cast<unsigned char>(c)] == k_space) {
                ++m_p;
            } else if (c == '#') {
                // Comments and ## structure comments run to the end of the line.
                while (m_p < m_end && *m_p != '\n') ++m_p;
                m_in_comment = m_p == m_end;
            } else {
                return;
            }
        }
        // Nothing here is a token: the window may drop all of it.
        if (!refill(m_p)) {
            m_in_comment = false;
            return;
        }
    }
}

[[gnu::always_inline]] inline void Lexer::lex_ascii(char c) {
    if ((c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.') {
        lex_number();
    } else if (c == '"') {
        lex_string();
    } else if (c == '[') {
        m_token.type = TokenType::array_begin;
        ++m_p;
    } else if (c == ']') {
        m_token.type = TokenType::array_end;
        ++m_p;
    } else {
        const char* start = m_p;
        while (m_p < m_end && !ends_word(*m_p)) ++m_p;
        m_token.type = TokenType::name;
        m_token.text = std::string_view(start, static_cast<size_t>(m_p - start));
    }
}

const Token& Lexer::next() {
    for (;;) {
        skip_space_and_comments();
        m_token = Token{};
        m_token.line = m_line;
        m_token.column = column_of(m_p);
        if (m_p >= m_end) return m_token;
        const char* const start = m_p;
        const int line = m_line;
        const char* const line_start = m_line_start;
        const int bias = m_column_bias;
        const char c = *m_p;
        if (static_cast<unsigned char>(c) >= 0x80) {
            lex_binary();
            // A definition (no token; its string was read by a nested next()) or an end marker.
            if (m_token.type == TokenType::end) continue;
        } else {
            lex_ascii(c);
        }
        // A token that reaches the window's end may be cut off: read on and lex it again.
        if (m_p == m_end && m_window && !m_window->at_end()) {
            m_p = start;
            m_line = line;
            m_line_start = line_start;
            m_column_bias = bias;
            refill(start);
            continue;
        }
        return m_token;
    }
}

namespace {

// Clinger's fast path (Clinger 1990, "How to read floating point numbers accurately"): with at
// most 15 digits (an exact integer w < 10^15 < 2^53) and a decimal exponent |e| <= 22 (10^|e|
// exact), w * 10^e or w / 10^-e is one correctly rounded operation: the same double from_chars
// returns. Covers `.5`, `1.`, `-0`, `1e-05`, `25`. Returns false (nothing consumed) for anything
// else: more digits, bigger exponents, malformed words, which from_chars then decides.
bool fast_number(const char* p, const char* end, const char*& out_end, double& out_value,
                 bool& out_integer) {
    static constexpr double k_pow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                         1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                         1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
    const bool negative = *p == '-';
    if (*p == '-' || *p == '+') ++p;
    // Up to 15 digits in all (leading zeros included) keep w below 10^15 < 2^53.
    uint64_t w = 0;
    int digits = 0;
    int exponent = 0;
    bool integer = true;
    while (p < end && static_cast<unsigned>(*p - '0') < 10u) {
        w = w * 10 + static_cast<uint64_t>(*p++ - '0');
        ++digits;
    }
    if (p < end && *p == '.') {
        integer = false;
        const char* fraction = ++p;
        while (p < end && static_cast<unsigned>(*p - '0') < 10u)
            w = w * 10 + static_cast<uint64_t>(*p++ - '0');
        digits += static_cast<int>(p - fraction);
        exponent = -static_cast<int>(p - fraction);
    }
    if (digits == 0 || digits > 15) return false;
    if (p < end && (*p == 'e' || *p == 'E')) {
        integer = false;
        ++p;
        const bool negative_exponent = p < end && *p == '-';
        if (p < end && (*p == '-' || *p == '+')) ++p;
        if (p == end || *p < '0' || *p > '9') return false;
        int e = 0;
        while (p < end && *p >= '0' && *p <= '9') {
            if (e < 10000) e = e * 10 + (*p - '0');
            ++p;
        }
        exponent += negative_exponent ? -e : e;
    }
    if (p < end && !ends_word(*p)) return false;
    if (exponent < -22 || exponent > 22) {
        if (w != 0) return false;
        exponent = 0;  // zero with any exponent
    }
    const double m = static_cast<double>(w);
    const double v = exponent < 0 ? m / k_pow10[-exponent] : m * k_pow10[exponent];
    out_value = negative ? -v : v;
    out_end = p;
    out_integer = integer;
    return true;
}

}  // namespace

void Lexer::lex_number() {
    const char* start = m_p;
    {
        const char* end = nullptr;
        double value = 0.0;
        bool integer = true;
        if (fast_number(start, m_end, end, value, integer) && std::fabs(value) <= k_float_max) {
            m_p = end;
            m_token.type = TokenType::number;
            m_token.number = value;
            m_token.integer = integer;
            return;
        }
    }
    // One pass to the end of the word, noting whether it is written as an integer.
    const char* p = m_p;
    bool integer = true;
    while (p < m_end && !ends_word(*p)) {
        const char c = *p++;
        integer &= c != '.' && c != 'e' && c != 'E';
    }
    m_p = p;
    const char* first = start + (*start == '+');
    double value = 0.0;
    auto [ptr, ec] = std::from_chars(first, m_p, value);
    if (ec == std::errc() && ptr == m_p && first != m_p && std::fabs(value) <= k_float_max) {
        m_token.type = TokenType::number;
        m_token.number = value;
        m_token.integer = integer;
        return;
    }
    const std::string_view text(start, static_cast<size_t>(m_p - start));
    if (ec == std::errc::result_out_of_range && ptr == m_p &&
        (text.find("e-") != std::string_view::npos || text.find("E-") != std::string_view::npos)) {
        value = 0.0;  // underflow: a tiny number is zero
        ec = std::errc();
    }
    // from_chars also accepts "inf" and "nan" after a sign: not RIB numbers.
    if (ec == std::errc::invalid_argument || ptr != m_p || first == m_p ||
        (ec == std::errc() && !std::isfinite(value))) {
        error(m_token.line, m_token.column, fmt::format("malformed number '{}'", printable(text)));
        return;
    }
    if (ec == std::errc::result_out_of_range || !(std::fabs(value) <= k_float_max)) {
        error(m_token.line, m_token.column,
              fmt::format("number '{}' is out of range", printable(text)));
        return;
    }
    m_token.type = TokenType::number;
    m_token.number = value;
    m_token.integer = integer;
}

void Lexer::lex_string() {
    const int line = m_token.line;
    const int column = m_token.column;
    const char* start = ++m_p;
    // Fast path: no escapes, the contents are a view into the buffer.
    while (m_p < m_end && *m_p != '"' && *m_p != '\\') {
        if (*m_p == '\n') new_line(m_p + 1);
        ++m_p;
    }
    if (m_p < m_end && *m_p == '"') {
        m_token.type = TokenType::string;
        m_token.text = std::string_view(start, static_cast<size_t>(m_p - start));
        ++m_p;
        return;
    }
    m_scratch.assign(start, m_p);
    while (m_p < m_end && *m_p != '"') {
        char c = *m_p++;
        if (c == '\n') new_line(m_p);
        if (c != '\\' || m_p >= m_end) {
            m_scratch += c;
            continue;
        }
        // C escapes (RISpec C.2); an unknown escape keeps its backslash (Windows paths).
        const char e = *m_p++;
        switch (e) {
            case 'n':
                m_scratch += '\n';
                break;
            case 't':
                m_scratch += '\t';
                break;
            case 'r':
                m_scratch += '\r';
                break;
            case 'b':
                m_scratch += '\b';
                break;
            case 'f':
                m_scratch += '\f';
                break;
            case '\\':
                m_scratch += '\\';
                break;
            case '"':
                m_scratch += '"';
                break;
            case '\'':
                m_scratch += '\'';
                break;
            case '\r':
                if (m_p < m_end && *m_p == '\n') ++m_p;
                new_line(m_p);
                break;
            case '\n':
                new_line(m_p);
                break;
            default:
                if (e >= '0' && e <= '7') {
                    int v = e - '0';
                    for (int k = 0; k < 2 && m_p < m_end && *m_p >= '0' && *m_p <= '7'; ++k)
                        v = v * 8 + (*m_p++ - '0');
                    m_scratch += static_cast<char>(v & 0xff);
                } else {
                    m_scratch += '\\';
                    m_scratch += e;
                }
        }
    }
    if (m_p >= m_end) {
        error(line, column, "unterminated string");
        m_token.type = TokenType::error;
        return;
    }
    ++m_p;
    m_token.type = TokenType::string;
    m_token.text = m_scratch;
}

void Lexer::lex_binary() {
    const auto* p = reinterpret_cast<const unsigned char*>(m_p);
    const auto* end = reinterpret_cast<const unsigned char*>(m_end);
    const int line = m_token.line;
    const int column = m_token.column;
    m_floats.clear();
    const BinaryToken b = decode_binary(p, end, m_floats);
    if (b.kind == BinaryKind::truncated) {
        error(line, column,
              fmt::format("binary token \\{:o} is cut off by the end of the file", p[0]));
        m_p = m_end;
        m_token.type = TokenType::error;
        return;
    }
    m_p += b.length;
    switch (b.kind) {
        case BinaryKind::number:
            m_token.type = TokenType::number;
            m_token.number = b.number;
            m_token.integer = p[0] <= 0203;
            if (!(std::fabs(b.number) <= k_float_max)) {
                error(line, column, "binary number is not a finite float");
                m_token.type = TokenType::error;
            }
            return;
        case BinaryKind::string:
            m_token.type = TokenType::string;
            m_token.text = b.text;
            return;
        case BinaryKind::float_array:
            for (float f : m_floats) {
                if (!std::isfinite(f)) {
                    error(line, column, "binary float array holds a value that is not finite");
                    m_token.type = TokenType::error;
                    return;
                }
            }
            m_token.type = TokenType::float_array;
            m_token.floats = m_floats.data();
            m_token.float_count = m_floats.size();
            return;
        case BinaryKind::request_ref:
            if (!m_request_defined[b.code]) {
                error(line, column, fmt::format("binary request code {} is not defined", b.code));
                m_token.type = TokenType::error;
                return;
            }
            m_token.type = TokenType::name;
            m_token.text = m_request_codes[b.code];
            return;
        case BinaryKind::string_ref:
            if (b.code >= m_string_defined.size() || !m_string_defined[b.code]) {
                error(line, column, fmt::format("binary string {} is not defined", b.code));
                m_token.type = TokenType::error;
                return;
            }
            m_token.type = TokenType::string;
            m_token.text = m_strings[b.code];
            return;
        case BinaryKind::define_request:
        case BinaryKind::define_string: {
            if (m_define_depth > 0) {
                error(line, column, "a binary definition must be followed by a string");
                m_token.type = TokenType::error;
                return;
            }
            ++m_define_depth;
            next();
            --m_define_depth;
            if (m_token.type == TokenType::error) return;
            if (m_token.type != TokenType::string) {
                error(line, column,
                      fmt::format("a binary definition must be followed by a "
                                  "string, found {}",
                                  describe(m_token)));
                return;
            }
            std::string value(m_token.text);  // may view m_strings, which may grow below
            if (b.kind == BinaryKind::define_request) {
                m_request_codes[b.code] = std::move(value);
                m_request_defined[b.code] = true;
            } else {
                if (b.code >= m_strings.size()) {
                    m_strings.resize(b.code + 1);
                    m_string_defined.resize(b.code + 1, false);
                }
                m_strings[b.code] = std::move(value);
                m_string_defined[b.code] = true;
            }
            m_token = Token{};  // type end: the caller reads on
            return;
        }
        case BinaryKind::end_marker:
            m_token.type = TokenType::end;
            return;
        case BinaryKind::bad:
        default:
            error(line, column, fmt::format("invalid binary token \\{:o}", p[0]));
            m_token.type = TokenType::error;
            return;
    }
}

}  // namespace tress::rib
