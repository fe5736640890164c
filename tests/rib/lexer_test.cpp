// The tokenizer on its own: token kinds, values, 1-based line and column of every token
// (CR LF and tabs included), and the integer flag that tells `1` from `1.`.
#include "reyes/rib/lexer.h"

#include <gtest/gtest.h>

namespace tress::rib {
namespace {

std::vector<Token> lex_all(std::string_view text, std::vector<std::string>* texts = nullptr) {
    Lexer lexer(text, std::make_shared<const std::string>("l.rib"));
    std::vector<Token> out;
    for (;;) {
        const Token& t = lexer.next();
        out.push_back(t);
        if (texts) texts->emplace_back(t.text);
        if (t.type == TokenType::end) return out;
    }
}

TEST(RibLexer, KindsValuesAndPositions) {
    std::vector<std::string> texts;
    const auto t = lex_all("Sphere\t1 -.5e1[\"a b\"]\r\n  # c\r\n  x_y:z 1.", &texts);
    ASSERT_EQ(t.size(), 9u);
    EXPECT_EQ(t[0].type, TokenType::name);
    EXPECT_EQ(texts[0], "Sphere");
    EXPECT_EQ(t[1].type, TokenType::number);
    EXPECT_TRUE(t[1].integer);
    EXPECT_EQ(t[1].column, 8);
    EXPECT_EQ(t[2].number, -5.0);
    EXPECT_FALSE(t[2].integer);
    EXPECT_EQ(t[3].type, TokenType::array_begin);
    EXPECT_EQ(t[3].column, 15);
    EXPECT_EQ(t[4].type, TokenType::string);
    EXPECT_EQ(texts[4], "a b");
    EXPECT_EQ(t[5].type, TokenType::array_end);
    EXPECT_EQ(t[6].type, TokenType::name);
    EXPECT_EQ(texts[6], "x_y:z");
    EXPECT_EQ(t[6].line, 3);
    EXPECT_EQ(t[6].column, 3);
    EXPECT_EQ(t[7].type, TokenType::number);
    EXPECT_FALSE(t[7].integer);  // "1." is a float
    EXPECT_EQ(t[8].type, TokenType::end);
}

TEST(RibLexer, ErrorTokensCarryTheirMessage) {
    std::vector<std::string> texts;
    const auto t = lex_all("1..2 -inf nan 3e39 \"open", &texts);
    EXPECT_EQ(lex_all("1e-400")[0].number, 0.0);  // underflow is zero, not an error
    EXPECT_EQ(t[0].type, TokenType::error);
    EXPECT_EQ(texts[0], "malformed number '1..2'");
    EXPECT_EQ(texts[1], "malformed number '-inf'");        // never an infinity
    EXPECT_EQ(t[2].type, TokenType::name);                 // a bare word, not a number
    EXPECT_EQ(texts[3], "number '3e39' is out of range");  // beyond float
    EXPECT_EQ(texts[4], "unterminated string");
    EXPECT_EQ(t[4].column, 20);
}

}  // namespace
}  // namespace tress::rib
