// RIB number tokens: the lexer's fast decimal path (Clinger's exact case) must give bit for bit
// the double std::from_chars gives, with the same integer flag and the same error message, on
// every form real files use (`.5`, `1.`, `-0`, `1e-05`, `+2`, long fractions, huge exponents)
// and on a fuzzed set of words made of digits, signs, dots and exponents. The reference below is
// the lexer's previous from_chars-only path, kept here to compare against.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "reyes/rib/lexer.h"
#include "rib_test_util.h"

namespace tress::rib {
namespace {

struct Lexed {
    TokenType type = TokenType::end;
    double number = 0.0;
    bool integer = false;
    std::string text;  // error message
};

Lexed lex_one(const std::string& word) {
    Lexer lexer(word, std::make_shared<const std::string>("n.rib"));
    const Token& t = lexer.next();
    return {t.type, t.number, t.integer, std::string(t.text)};
}

// Messages quote at most 40 characters of the word.
std::string quoted(const std::string& word) {
    return word.size() > 40 ? word.substr(0, 37) + "..." : word;
}

// The previous number path: from_chars on the whole word, with its error rules.
Lexed reference(const std::string& word) {
    const std::string_view text(word);
    const char* first = word.data() + (word[0] == '+');
    const char* end = word.data() + word.size();
    Lexed out;
    out.integer = text.find_first_of(".eE") == std::string_view::npos;
    double value = 0.0;
    auto [ptr, ec] = std::from_chars(first, end, value);
    if (ec == std::errc::result_out_of_range && ptr == end &&
        (text.find("e-") != std::string_view::npos || text.find("E-") != std::string_view::npos)) {
        value = 0.0;
        ec = std::errc();
    }
    const double k_max = std::numeric_limits<float>::max();
    if (ec == std::errc::invalid_argument || ptr != end || first == end ||
        (ec == std::errc() && !std::isfinite(value))) {
        out.type = TokenType::error;
        out.text = "malformed number '" + quoted(word) + "'";
        return out;
    }
    if (ec == std::errc::result_out_of_range || !(std::fabs(value) <= k_max)) {
        out.type = TokenType::error;
        out.text = "number '" + quoted(word) + "' is out of range";
        return out;
    }
    out.type = TokenType::number;
    out.number = value;
    return out;
}

uint64_t bits(double d) {
    uint64_t u;
    std::memcpy(&u, &d, sizeof u);
    return u;
}

void expect_same(const std::string& word) {
    const Lexed got = lex_one(word);
    const Lexed want = reference(word);
    ASSERT_EQ(got.type, want.type) << word;
    if (want.type == TokenType::number) {
        EXPECT_EQ(bits(got.number), bits(want.number)) << word << " " << got.number;
        EXPECT_EQ(got.integer, want.integer) << word;
    } else {
        EXPECT_EQ(got.text, want.text) << word;
    }
}

TEST(RibNumbers, EveryFormAgreesWithFromChars) {
    for (const char* w :
         {".5", "1.", "-0", "-0.0", "+0", "1e-05", "1E3", "-1.72693e-2", "+2", "7", "0.000", "25",
          "0.584706", "-.25", "-.5e1", "1e22", "1e23", "9007199254740993", "123456789012345",
          "1234567890123456", "0.1234567890123456789", "1.000000000000000000", "3e38", "3.4e38",
          "3.5e38", "3e39", "1e-400", "1e-45", "1e-46", "0e999", "-0e-999", "4.9e-324",
          "2.2250738585072014e-308", "0.00000000000000000000001", "1e", "1e+", "1e-",
          ".", "-", "+", "+-5", "-+5", "1..2", "1.2.3", "--1", "1e5.5", "0x10", "1f", "-inf",
          "-nan", "+infinity", "00012", "-00.0100", "1e0022", "1e-0022", "12345678901234567890"})
        expect_same(w);
}

TEST(RibNumbers, FuzzedWordsAgreeWithFromChars) {
    std::mt19937_64 rng(7);
    auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<uint64_t>(n)); };
    auto digits = [&](std::string& s, int n) {
        for (int i = 0; i < n; ++i) s += static_cast<char>('0' + pick(10));
    };
    const std::string junk = "0123456789.eE+-";
    for (int i = 0; i < 200000; ++i) {
        std::string w;
        if (i % 4 == 3) {
            // Any mix of number characters.
            const int n = 1 + pick(12);
            for (int k = 0; k < n; ++k) w += junk[static_cast<size_t>(pick(int(junk.size())))];
            if (!(w[0] >= '0' && w[0] <= '9') && w[0] != '-' && w[0] != '+' && w[0] != '.')
                w[0] = '1';
        } else {
            // Well-formed: sign, integer digits, fraction, exponent, each optional.
            if (pick(3) == 0) w += pick(2) ? '-' : '+';
            digits(w, pick(4) == 0 ? 0 : pick(18));
            if (pick(2)) {
                w += '.';
                digits(w, pick(19));
            }
            if (w.empty() || w == "-" || w == "+") w += '0';
            if (pick(3) == 0) {
                w += pick(2) ? 'e' : 'E';
                if (pick(2)) w += pick(2) ? '-' : '+';
                digits(w, 1 + pick(3));
            }
        }
        expect_same(w);
        if (HasFailure()) return;
    }
}

TEST(RibNumbers, BytesBeforeBracket) {
    // The distance to the next ']' from wherever the lexer is, also after one search found it.
    const std::string text = "[1 22 333] x [4] [5";
    Lexer lexer(text, std::make_shared<const std::string>("h.rib"));
    auto expect_distance = [&] {
        const size_t here = lexer.offset();
        const size_t bracket = text.find(']', here);
        EXPECT_EQ(lexer.bytes_before_bracket(),
                  (bracket == std::string::npos ? text.size() : bracket) - here)
            << "at " << here;
    };
    expect_distance();
    while (lexer.next().type != TokenType::end) {
        expect_distance();
        expect_distance();  // the cached answer
    }
}

TEST(RibNumbers, LargeArraysKeepEveryValue) {
    // Parameter arrays long enough for the parser's capacity estimate, with the width of the
    // values changing after the sampled start so the estimate is wrong both ways: every value
    // arrives, in order, and integer parameters keep their exact integers.
    for (const bool widen : {false, true}) {
        std::string text = "Attribute \"user\" \"float x\" [";
        std::vector<float> want;
        std::vector<int> want_ints;
        for (int i = 0; i < 5000; ++i) {
            const bool wide = (i >= 100) == widen;
            const double v = wide ? 100000.125 + i : i % 10;
            text += wide ? fmt::format("{:.3f} ", v) : fmt::format("{}\n", v);
            want.push_back(static_cast<float>(v));
        }
        text += "] \"int y\" [";
        for (int i = 0; i < 3000; ++i) {
            const int v = (i >= 100) == widen ? 16777217 + i : i % 10;
            text += fmt::format("{} ", v);
            want_ints.push_back(v);
        }
        text += "]\nWorldBegin\n";
        test::Quiet diagnostics;
        test::Recorder recorder;
        Reader reader(diagnostics);
        ASSERT_TRUE(reader.read_string(text, "big.rib", recorder));
        ASSERT_EQ(recorder.requests.size(), 2u);
        const Param* x = recorder.requests[0].params.find("x");
        const Param* y = recorder.requests[0].params.find("y");
        ASSERT_TRUE(x && y);
        EXPECT_EQ(x->floats, want);
        EXPECT_EQ(y->ints, want_ints);
    }
}

}  // namespace
}  // namespace tress::rib
