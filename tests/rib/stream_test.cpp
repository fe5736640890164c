// The streamed RIB input against the whole-buffer path it replaced: a Lexer reading a ByteStream
// through a ByteWindow of 1, 2, 3, 7, 64 or 4096 bytes (and reads of 3 bytes, as from a pipe)
// gives the same tokens (type, text, number, integer flag, floats, line, column, offset) and the
// same end location as a Lexer over the whole buffer, for ASCII, binary and gzip input: the rib
// tests' data files, snippets of every lexical form and error, tokens far longer than the
// window, and fuzzed mutations of all of them. The Reader gives the same requests and
// diagnostics (truncated and corrupt gzip included, located where the inflated bytes end), also
// from a real pipe; ByteWindow grows for a long token and returns to its size; the array-size
// hint is exact when the window holds the ']' and a lower bound otherwise.
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "reyes/rib/lexer.h"
#include "reyes/rib/source.h"
#include "reyes/rib/window.h"
#include "rib_encode_util.h"
#include "rib_test_util.h"

namespace tress::rib {
namespace {

constexpr size_t k_windows[] = {1, 2, 3, 7, 64, 4096};
constexpr size_t k_reads[] = {SIZE_MAX, 3};

struct Lexed {
    std::vector<std::string> tokens;  // one line per token, everything it carries
    std::vector<std::pair<size_t, bool>> brackets;  // bytes_before_bracket() after each token
    std::string end;                                // here() at the end
    std::string error;                              // the stream's (or gunzip's) error
};

std::string show(const Token& t, size_t offset) {
    std::string s = fmt::format("{}:{} type {} \"{}\" {:a} {} @{}", t.line, t.column,
                                static_cast<int>(t.type), t.text, t.number, t.integer, offset);
    for (size_t i = 0; i < t.float_count; ++i) s += fmt::format(" {:a}", t.floats[i]);
    return s;
}

Lexed lex(Lexer& lexer) {
    Lexed out;
    for (;;) {
        const Token& t = lexer.next();
        out.tokens.push_back(show(t, lexer.offset()));
        bool exact = false;
        const size_t b = lexer.bytes_before_bracket(&exact);
        out.brackets.emplace_back(b, exact);
        if (t.type == TokenType::end) break;
    }
    out.end = fmt::format("{}:{}", lexer.here().line, lexer.here().column);
    return out;
}

auto file_name() {
    return std::make_shared<const std::string>("s.rib");
}

// The reference: the whole input in memory (inflated first if it is gzip).
Lexed lex_whole(std::string_view bytes) {
    ByteBuffer inflated;
    std::string error;
    if (is_gzip(bytes)) {
        if (gunzip(bytes, inflated, error) == InflateStatus::ok) error.clear();
        bytes = inflated.view();
    }
    Lexer lexer(bytes, file_name());
    Lexed out = lex(lexer);
    out.error = error;
    return out;
}

Lexed lex_streamed(std::string_view bytes, size_t window, size_t max_read) {
    ByteStream stream;
    stream.open_memory(bytes, max_read);
    Lexer lexer(stream, file_name(), window);
    Lexed out = lex(lexer);
    out.error = stream.error();
    return out;
}

// Same tokens and end as the whole buffer; the bracket distance equal where the streamed lexer
// says it is exact, never more than the true one otherwise.
void expect_same(std::string_view bytes, const std::string& label, size_t window, size_t reads) {
    const Lexed want = lex_whole(bytes);
    const Lexed got = lex_streamed(bytes, window, reads);
    const std::string where = fmt::format("{} (window {}, reads {})", label, window,
                                          reads == SIZE_MAX ? 0 : reads);
    for (size_t i = 0; i < std::min(want.tokens.size(), got.tokens.size()); ++i) {
        ASSERT_EQ(got.tokens[i], want.tokens[i]) << where << ", token " << i;
        const auto [distance, exact] = got.brackets[i];
        ASSERT_TRUE(want.brackets[i].second);
        if (exact) {
            ASSERT_EQ(distance, want.brackets[i].first) << where << ", token " << i;
        } else {
            ASSERT_LE(distance, want.brackets[i].first) << where << ", token " << i;
        }
    }
    ASSERT_EQ(got.tokens.size(), want.tokens.size()) << where;
    EXPECT_EQ(got.end, want.end) << where;
    EXPECT_EQ(got.error, want.error) << where;
}

void expect_same_everywhere(std::string_view bytes, const std::string& label) {
    for (const size_t window : k_windows)
        for (const size_t reads : k_reads) {
            expect_same(bytes, label, window, reads);
            if (testing::Test::HasFatalFailure()) return;
        }
}

std::string data(const std::string& name) {
    std::string text;
    std::string why;
    EXPECT_TRUE(read_whole_file(test::data_path(name), text, why)) << name << ": " << why;
    return text;
}

// Snippets of every lexical form and error, boundaries anywhere in them.
std::vector<std::string> ascii_snippets() {
    std::vector<std::string> s = {
        "",
        " ",
        "\n\n\r\n",
        "Sphere\t1 -.5e1[\"a b\"]\r\n  # c\r\n  x_y:z 1.",
        "1..2 -inf nan 3e39 \"open",
        "1e-400 1e400 +5 -0 .5 1. 00012 1.5e+3 123456789012345678901234 1e 2e+ 0x10 --1",
        R"rib(Surface "a\nb\t\"q\"\\ \101\7 \r\b\f\' end" "x\
y" "z\)" "\q" "c:\path")rib",
        "\"x\\\r\ny\" \"multi\nline\nstring\" after",
        "##RenderMan RIB\n# c # d\nWorldBegin # trailing\n#\n#no newline at the end",
        "[1 22 333] x [4] [5",
        "Curves \"cubic\" [4] \"nonperiodic\" \"P\" [0 0 0 1 1 1 2 2 2 3 3 3] "
        "\"constantwidth\" 0.1\n",
        "]]][[ \"\" \"\"\"\" [\"a\"\"b\"]#c\n1#d",
        "\t\t\tTranslate\t1\t2\t3\n\x7f\x01 Rotate 90 0 0 1",
    };
    // Tokens far longer than the small windows: a string, a name, a number, a comment.
    s.push_back("Attribute \"user\" \"string s\" \"" + std::string(5000, 'a') + "\" 1");
    s.push_back(std::string(300, 'N') + " 2 " + std::string(400, '7') + "e-390 x");
    s.push_back("# " + std::string(10000, '-') + "\nWorldBegin\n" + std::string(5000, ' ') + "]");
    std::string big = "Points \"P\" [";
    for (int i = 0; i < 3000; ++i) big += fmt::format("{}.{} ", i, i % 7);
    s.push_back(big + "] \"width\" 0.5\n");
    return s;
}

std::vector<std::string> binary_snippets() {
    std::vector<std::string> out;
    out.push_back(test::binary_twin());
    test::BinaryWriter w;
    w.ascii("Format ");
    for (int width = 1; width <= 4; ++width) w.integer(-3 - width * 1000, width);
    w.fixed(-1.5, 1, 2);
    w.fixed(2.25, 2, 4);
    w.float32(-0.0f);
    w.float64(1e300);  // beyond float: an error token
    w.string(std::string(15, 's'));
    w.string(std::string(200, 'L'));  // 0240: a one-byte length
    w.byte(0241);                     // a two-byte length
    w.be(700, 2);
    w.ascii(std::string(700, 'm'));
    std::vector<float> floats(300);
    for (size_t i = 0; i < floats.size(); ++i) floats[i] = 0.25f * static_cast<float>(i) - 7;
    w.ascii("[");
    w.floats({1.0f, 2.0f});
    w.ascii("]");
    w.byte(0311);  // a float array with a two-byte count, longer than the small windows
    w.be(floats.size(), 2);
    for (float f : floats) w.be(std::bit_cast<uint32_t>(f), 4);
    w.define_request(7, "WorldBegin");
    w.request(7);
    w.byte(0316);  // a two-byte string index
    w.be(300, 2);
    w.string("far");
    w.byte(0320);
    w.be(300, 2);
    w.byte(0377);       // ignored
    w.request(9);       // undefined
    w.string_ref(200);  // undefined
    w.byte(0330);       // reserved
    w.define_string(3, "x");
    w.byte(0314);  // a definition followed by a number
    w.byte(8);
    w.integer(5, 1);
    w.byte(0314);  // ... by another definition
    w.byte(8);
    w.define_string(4, "y");
    w.ascii(" Sphere 1 -1 1 360\n");
    out.push_back(w.bytes);
    // Cut off inside a token of each kind.
    for (const size_t cut : {1, 5, 40, 300, 1000, 1500})
        if (cut < w.bytes.size()) out.push_back(w.bytes.substr(0, w.bytes.size() - cut));
    return out;
}

TEST(RibStream, DataFilesLexAsTheWholeBuffer) {
    for (const char* name : {"twin.rib", "twin.rib.gz", "exporter_style.rib", "malformed.rib",
                             "archive/main.rib", "archive/gz.rib", "archive/searchpath.rib",
                             "archive/bad_inside.rib"}) {
        expect_same_everywhere(data(name), name);
        if (HasFatalFailure()) return;
    }
}

TEST(RibStream, SnippetsLexAsTheWholeBuffer) {
    const auto ascii = ascii_snippets();
    for (size_t i = 0; i < ascii.size(); ++i) {
        expect_same_everywhere(ascii[i], fmt::format("ascii snippet {}", i));
        if (HasFatalFailure()) return;
    }
    const auto binary = binary_snippets();
    for (size_t i = 0; i < binary.size(); ++i) {
        expect_same_everywhere(binary[i], fmt::format("binary snippet {}", i));
        if (HasFatalFailure()) return;
    }
}

std::vector<std::string> gzip_inputs() {
    std::vector<std::string> out;
    const std::string text = data("exporter_style.rib");
    const std::string gz = test::gzip_bytes(text);
    out.push_back(gz);
    out.push_back(test::gzip_bytes(test::binary_twin()));
    out.push_back(gz + test::gzip_bytes("WorldBegin\nWorldEnd\n"));  // two members
    out.push_back(gz + "trailing junk");                            // ignored after the end
    out.push_back(gz + "\x1f");                                     // half a magic number
    out.push_back(std::string("\x1f\x8b", 2));                      // a header cut off
    out.push_back(test::gzip_bytes(""));
    for (const size_t cut : {size_t(3), size_t(8), gz.size() / 2, gz.size() - 20})
        out.push_back(gz.substr(0, gz.size() - cut));  // truncated
    for (const size_t at : {size_t(12), gz.size() / 3, gz.size() / 2}) {
        std::string bad = gz;  // corrupt
        bad[at] = static_cast<char>(bad[at] ^ 0x5a);
        out.push_back(bad);
    }
    std::string bad_trailer = gz;
    bad_trailer[gz.size() - 6] ^= 1;  // a wrong CRC
    out.push_back(bad_trailer);
    return out;
}

TEST(RibStream, GzipLexesAsTheInflatedBuffer) {
    const auto inputs = gzip_inputs();
    for (size_t i = 0; i < inputs.size(); ++i) {
        expect_same_everywhere(inputs[i], fmt::format("gzip input {}", i));
        if (HasFatalFailure()) return;
    }
    // The cases that must fail do, with gunzip's messages.
    EXPECT_EQ(lex_streamed(inputs[7], 7, 3).error,
              "the compressed data ends early (truncated gzip file)");
    EXPECT_NE(lex_streamed(inputs[11], 64, SIZE_MAX).error.find("corrupt gzip data ("),
              std::string::npos);
}

int fuzz_rounds(int default_rounds) {
    const char* env = std::getenv("TRESS_RIB_FUZZ_ROUNDS");
    return env ? std::max(1, std::atoi(env)) : default_rounds;
}

TEST(RibStream, MutatedInputsLexAsTheWholeBuffer) {
    // Byte flips (high-bit bytes too), deletions, insertions of binary codes and truncations of
    // every input above, each at a random window and read size.
    std::vector<std::string> corpus = ascii_snippets();
    for (std::string& b : binary_snippets()) corpus.push_back(std::move(b));
    for (const char* name : {"twin.rib", "exporter_style.rib", "malformed.rib"})
        corpus.push_back(data(name));
    const std::string gz = test::gzip_bytes(data("twin.rib"));
    uint32_t state = 2024;
    auto next = [&] {
        state = state * 1664525u + 1013904223u;
        return state >> 8;
    };
    const int rounds = fuzz_rounds(400);
    for (int round = 0; round < rounds; ++round) {
        std::string text = round % 5 == 4 ? gz : corpus[next() % corpus.size()];
        const int edits = 1 + static_cast<int>(next() % 6);
        for (int e = 0; e < edits && !text.empty(); ++e) {
            const size_t at = next() % text.size();
            switch (next() % 4) {
                case 0:
                    text[at] = static_cast<char>(next());
                    break;
                case 1:
                    text.erase(at, 1 + next() % 16);
                    break;
                case 2:
                    text.insert(at, 1, static_cast<char>(0200 + next() % 0200));
                    break;
                default:
                    if (next() % 4 == 0) text.resize(at);
                    break;
            }
        }
        const size_t window = k_windows[next() % std::size(k_windows)];
        const size_t reads = next() % 2 ? SIZE_MAX : 1 + next() % 5;
        expect_same(text, fmt::format("mutation round {}", round), window, reads);
        if (HasFatalFailure()) return;
    }
}

struct ReadResult {
    std::vector<std::string> requests;
    std::vector<std::string> messages;
};

// The whole-buffer reader: gzip inflated up front, its error reported where the text ends.
ReadResult read_whole(std::string_view bytes) {
    test::Quiet d;
    test::Recorder rec;
    Reader reader(d);
    ByteBuffer inflated;
    std::string error;
    const bool gzip = is_gzip(bytes);
    if (gzip && gunzip(bytes, inflated, error) != InflateStatus::ok) {
        reader.read_string(inflated.view(), "r.rib", rec);
        Lexer lexer(inflated.view(), std::make_shared<const std::string>("r.rib"));
        while (lexer.next().type != TokenType::end) {
        }
        d.error(lexer.here(), {}, error);
    } else {
        reader.read_string(gzip ? inflated.view() : bytes, "r.rib", rec);
    }
    return {test::dump_all(rec.requests), test::messages(d)};
}

ReadResult read_streamed(std::string_view bytes, size_t window, size_t reads) {
    test::Quiet d;
    test::Recorder rec;
    Reader reader(d);
    reader.set_window(window, reads);
    reader.read_string(bytes, "r.rib", rec);
    return {test::dump_all(rec.requests), test::messages(d)};
}

TEST(RibStream, ReaderGivesTheSameRequestsAndDiagnostics) {
    std::vector<std::string> inputs = ascii_snippets();
    for (std::string& b : binary_snippets()) inputs.push_back(std::move(b));
    for (std::string& g : gzip_inputs()) inputs.push_back(std::move(g));
    for (const char* name : {"twin.rib", "exporter_style.rib", "malformed.rib", "twin.rib.gz"})
        inputs.push_back(data(name));
    for (size_t i = 0; i < inputs.size(); ++i) {
        const ReadResult want = read_whole(inputs[i]);
        for (const size_t window : k_windows) {
            const ReadResult got = read_streamed(inputs[i], window, window == 7 ? 3 : SIZE_MAX);
            ASSERT_EQ(got.requests, want.requests) << "input " << i << ", window " << window;
            ASSERT_EQ(got.messages, want.messages) << "input " << i << ", window " << window;
        }
    }
}

TEST(RibStream, TruncatedAndCorruptGzipAreLocated) {
    // Where the inflated text ends, as the whole-buffer reader said (encoding_test has the
    // file-level cases); here at every window size.
    const std::string gz = test::gzip_bytes("WorldBegin\nSphere 1 -1 1 360\nWorldEnd\n");
    for (const size_t window : k_windows) {
        const ReadResult cut = read_streamed(gz.substr(0, gz.size() - 8), window, SIZE_MAX);
        ASSERT_EQ(cut.messages.size(), 1u) << window;
        EXPECT_EQ(cut.requests.size(), 3u);
        EXPECT_EQ(cut.messages.back(),
                  "r.rib:4:1: error: the compressed data ends early (truncated gzip file)")
            << window;
        std::string bad = gz;
        bad[gz.size() - 7] ^= 0x10;  // the CRC: every byte inflates, then the check fails
        const ReadResult corrupt = read_streamed(bad, window, SIZE_MAX);
        ASSERT_EQ(corrupt.messages.size(), 1u) << window;
        EXPECT_EQ(corrupt.messages[0], "r.rib:4:1: error: corrupt gzip data (incorrect data check)")
            << window;
        EXPECT_EQ(corrupt.requests.size(), 3u);
    }
}

TEST(RibStream, WindowGrowsForALongTokenAndShrinksBack) {
    std::string bytes(100, 'x');
    ByteStream stream;
    stream.open_memory(bytes, SIZE_MAX);
    ByteWindow window(stream, 8);
    ASSERT_TRUE(window.refill(window.begin()));
    EXPECT_EQ(window.end() - window.begin(), 8);
    // Keeping everything: the window doubles and reads on.
    for (size_t want : {16, 32, 64, 100}) {
        window.refill(window.begin());
        EXPECT_EQ(static_cast<size_t>(window.end() - window.begin()), want);
    }
    EXPECT_EQ(window.capacity(), 128u);
    EXPECT_FALSE(window.at_end());
    EXPECT_FALSE(window.refill(window.begin() + 98));  // the end: nothing more, 2 bytes kept
    EXPECT_TRUE(window.at_end());
    EXPECT_EQ(window.offset(), 98u);
    EXPECT_EQ(window.end() - window.begin(), 2);

    ByteStream again;
    again.open_memory(bytes, SIZE_MAX);
    ByteWindow w2(again, 8);
    w2.refill(w2.begin());
    w2.refill(w2.begin());
    EXPECT_EQ(w2.capacity(), 16u);
    w2.refill(w2.begin() + 13);  // 3 bytes kept: back to the base size
    EXPECT_EQ(w2.capacity(), 8u);
    EXPECT_EQ(w2.offset(), 13u);
    EXPECT_EQ(std::string(w2.begin(), w2.end()), std::string(8, 'x'));
}

TEST(RibStream, ChunkedInflateMatchesGunzip) {
    const std::string text = data("exporter_style.rib");
    const std::string gz = test::gzip_bytes(text) + test::gzip_bytes(text);
    for (const size_t chunk : {1, 7, 4096}) {
        ByteStream stream;
        stream.open_memory(gz, chunk == 7 ? 2 : SIZE_MAX);
        EXPECT_TRUE(stream.gzip());
        std::string out;
        char buffer[4096];
        while (const size_t n = stream.read(buffer, chunk)) out.append(buffer, n);
        EXPECT_FALSE(stream.failed()) << stream.error();
        EXPECT_EQ(out, text + text) << chunk;
    }
}

TEST(RibStream, ReadsAPipe) {
    // A gzip file written into a pipe a few bytes at a time, read through /dev/fd.
    const std::string gz = data("twin.rib.gz");
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    std::thread writer([&] {
        for (size_t i = 0; i < gz.size(); i += 5)
            if (write(fds[1], gz.data() + i, std::min<size_t>(5, gz.size() - i)) < 0) break;
        close(fds[1]);
    });
    test::Quiet d;
    test::Recorder streamed;
    Reader reader(d);
    reader.set_window(7);
    const bool ok = reader.read_file(fmt::format("/dev/fd/{}", fds[0]), streamed);
    writer.join();
    close(fds[0]);
    ASSERT_TRUE(ok) << fmt::format("{}", fmt::join(test::messages(d), "\n"));
    const ReadResult want = read_whole(gz);
    EXPECT_EQ(test::dump_all(streamed.requests), want.requests);
    EXPECT_FALSE(want.requests.empty());
}

}  // namespace
}  // namespace tress::rib
