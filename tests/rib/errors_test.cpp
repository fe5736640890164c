// Malformed RIB: every error is reported at its exact line and column in the
// `file:line:col: error: message [Request]` form, the reader resynchronises at the next request
// and goes on, well-formed requests in between still reach the handler, and nothing crashes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include "reyes/rib/signatures.h"
#include "reyes/rib/source.h"
#include "rib_test_util.h"

namespace tress::rib {
namespace {

using test::Recorder;

TEST(RibErrors, EveryErrorOfAMalformedFileInOneRun) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    const std::string path = test::data_path("malformed.rib");
    EXPECT_FALSE(reader.read_file(path, rec));
    std::vector<std::string> want = {
        "2:1: error: expected a request name, found string \"stray\"",
        "3:10: error: argument 'zmin' must be a number, found string \"a\" [Sphere]",
        "4:1: error: too few arguments: expected 3 (dx dy dz), found 2 [Translate]",
        "5:16: error: unexpected number 5 after the arguments [Rotate]",
        "7:1: error: missing ']' for the array opened at 6:13 (found request Sphere) [Polygon]",
        "7:19: error: parameter \"Kd\" has no value (found request Frobnicate) [Sphere]",
        "8:1: warning: unknown request 'Frobnicate' (skipped) [Frobnicate]",
        "10:19: error: parameter \"Kd\" is a uniform float but was given strings [Surface]",
        "11:7: error: argument 'color' must be 3 numbers, found an array of 2 numbers [Color]",
        "12:8: error: expected a parameter name (a string), found number 3 [Points]",
        "13:20: error: nested '[' inside an array [Polygon]",
        "15:1: error: expected a parameter name (a string), found ']' [Disk]",
        "16:18: error: bad inline declaration \"uniform flaot x\": unknown type 'flaot' "
        "[Attribute]",
        "17:18: error: parameter \"n\" is an integer but was given 2.5 [Attribute]",
        "18:8: error: parameter \"P\" (vertex point) has 5 values, not a multiple of 3 [Points]",
        "19:13: error: malformed number '2.3.4' [Translate]",
        "20:7: error: number '1e99' is out of range [Scale]",
        "21:10: error: unexpected string \"stray\" after the arguments [Identity]",
        "22:15: error: bad declaration \"uniform banana\": unknown type 'banana' [Declare]",
        "23:17: error: argument 'matrix' must be 16 numbers, found an array of 4 numbers "
        "[ConcatTransform]",
        "24:16: error: argument 'ustep' must be a number, found string \"three\" [Basis]",
        "25:14: error: unexpected number 7 after the arguments [AttributeEnd]",
        "28:1: error: missing ']' for the array opened at 27:31 (found request WorldEnd) "
        "[Option]",
        "29:32: error: array mixes numbers and strings (string \"red\") [Cylinder]",
        "30:15: error: unterminated string [Sphere]",
    };
    for (std::string& w : want) w = path + ":" + w;
    EXPECT_EQ(test::messages(d), want);
    EXPECT_EQ(d.error_count(), 24);
    EXPECT_EQ(d.warning_count(), 1);
    // The second Frobnicate is counted, not repeated.
    EXPECT_EQ(d.repeated(),
              (std::vector<std::pair<std::string, int>>{{"unknown request Frobnicate", 1}}));
    // The well-formed requests between the errors came through, in order.
    EXPECT_EQ(rec.names(), (std::vector<std::string>{"WorldBegin", "Cone", "Display", "WorldEnd"}));
    EXPECT_EQ(rec.requests[1].loc.line, 15);
    EXPECT_EQ(rec.requests[1].loc.column, 3);
}

TEST(RibErrors, TruncatedAsciiFiles) {
    struct Case {
        const char* text;
        const char* message;
    };
    const Case cases[] = {
        {"WorldBegin\nPolygon \"P\" [0 0 0 1 0",
         "cut.rib:2:23: error: missing ']' for the array opened at 2:13 (found end of file) "
         "[Polygon]"},
        {"WorldBegin\nSphere 1 -1",
         "cut.rib:2:1: error: too few arguments: expected 4 (radius zmin zmax thetamax), found 2 "
         "[Sphere]"},
        {"WorldBegin\nSurface \"plastic\" \"Kd\"",
         "cut.rib:2:19: error: parameter \"Kd\" has no value (found end of file) [Surface]"},
        {"WorldBegin\nTransform [1 0 0 0 0 1",
         "cut.rib:2:23: error: missing ']' for the array opened at 2:11 (found end of file) "
         "[Transform]"},
        {"WorldBegin\nConcatTransform 1 0 0 0 0 1",
         "cut.rib:2:28: error: argument 'matrix' must be 16 numbers, found 6 then end of file "
         "[ConcatTransform]"},
        {"WorldBegin\nDisplay \"x\" \"file\" \"rgb",
         "cut.rib:2:20: error: unterminated string [Display]"},
    };
    for (const Case& c : cases) {
        test::Quiet d;
        Reader reader(d);
        Recorder rec;
        EXPECT_FALSE(reader.read_string(c.text, "cut.rib", rec));
        EXPECT_EQ(test::messages(d), std::vector<std::string>{c.message}) << c.text;
        EXPECT_EQ(rec.names(), std::vector<std::string>{"WorldBegin"}) << c.text;
    }
}

TEST(RibErrors, LexicalErrorAfterACompleteRequestDoesNotLoseIt) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_FALSE(reader.read_string("Sphere 1 -1 1 360 1..2 Disk 0 1 360", "x.rib", rec));
    EXPECT_EQ(rec.names(), (std::vector<std::string>{"Sphere", "Disk"}));
    // Reported outside any request: the Sphere was complete.
    EXPECT_EQ(test::messages(d),
              std::vector<std::string>{"x.rib:1:19: error: malformed number '1..2'"});
}

TEST(RibErrors, ErrorsInsideSkippedTextAreStillReported) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_FALSE(reader.read_string("Translate \"a\" 1..2 3\nWorldBegin", "x.rib", rec));
    EXPECT_EQ(
        test::messages(d),
        (std::vector<std::string>{
            "x.rib:1:11: error: argument 'dx' must be a number, found string \"a\" [Translate]",
            "x.rib:1:15: error: malformed number '1..2' [Translate]"}));
    EXPECT_EQ(rec.names(), std::vector<std::string>{"WorldBegin"});
}

TEST(RibErrors, UnknownRequestsWarnOncePerNameAndStrictMakesThemErrors) {
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_TRUE(reader.read_string("Foo 1\nBar\nFoo [2]\nWorldBegin\nFoo", "u.rib", rec));
    EXPECT_EQ(test::messages(d), (std::vector<std::string>{
                                     "u.rib:1:1: warning: unknown request 'Foo' (skipped) [Foo]",
                                     "u.rib:2:1: warning: unknown request 'Bar' (skipped) [Bar]"}));
    EXPECT_EQ(rec.names(), std::vector<std::string>{"WorldBegin"});
    test::Quiet strict;
    strict.set_strict(true);
    Reader strict_reader(strict);
    EXPECT_FALSE(strict_reader.read_string("Foo 1\nWorldBegin", "u.rib", rec));
    EXPECT_EQ(strict.error_count(), 1);
}

// Rounds of the random-input tests; TRESS_RIB_FUZZ_ROUNDS raises it for a long stress run.
int fuzz_rounds(int default_rounds) {
    const char* env = std::getenv("TRESS_RIB_FUZZ_ROUNDS");
    return env ? std::max(1, std::atoi(env)) : default_rounds;
}

TEST(RibErrors, GarbageNeverCrashes) {
    // Deterministic pseudo-random bytes, ASCII-heavy and binary, fed through the whole reader.
    uint32_t state = 12345;
    auto next = [&] {
        state = state * 1664525u + 1013904223u;
        return state >> 24;
    };
    const std::string_view alphabet =
        "Sphere Polygon \"P\" [0 1.5 -2e3 ] # \n\r\"uniform float x\"";
    const int rounds = fuzz_rounds(300);
    for (int round = 0; round < rounds; ++round) {
        std::string text;
        const int n = 1 + static_cast<int>(next() % 400);
        for (int i = 0; i < n; ++i) {
            const uint32_t r = next();
            text += r < 200 ? alphabet[r % alphabet.size()] : static_cast<char>(next());
        }
        test::Quiet d;
        Reader reader(d);
        Recorder rec;
        reader.read_string(text, "fuzz.rib", rec);
        for (const Diagnostic& m : d.all()) {
            EXPECT_GE(m.loc.line, 1);
            EXPECT_GE(m.loc.column, 1);
        }
    }
}

TEST(RibErrors, MutatedRealFilesNeverCrash) {
    // Byte flips (high-bit bytes too), deletions and truncations of a real scene, as text and
    // gzip-compressed.
    std::string original;
    std::string why;
    ASSERT_TRUE(read_whole_file(test::data_path("exporter_style.rib"), original, why));
    std::string gz;
    ASSERT_TRUE(read_whole_file(test::data_path("twin.rib.gz"), gz, why));
    uint32_t state = 99;
    auto next = [&] {
        state = state * 1664525u + 1013904223u;
        return state >> 8;
    };
    const int rounds = fuzz_rounds(200);
    for (int round = 0; round < rounds; ++round) {
        std::string text = round % 4 == 3 ? gz : original;
        const int edits = 1 + static_cast<int>(next() % 8);
        for (int e = 0; e < edits && !text.empty(); ++e) {
            const size_t at = next() % text.size();
            switch (next() % 3) {
                case 0:
                    text[at] = static_cast<char>(next());
                    break;
                case 1:
                    text.erase(at, 1 + next() % 16);
                    break;
                default:
                    text.resize(at);
                    break;
            }
        }
        test::Quiet d;
        Reader reader(d);
        Recorder rec;
        reader.read_string(text, "mutated.rib", rec);
        for (const Request& r : rec.requests) {
            const Signature* sig = find_signature(r.name);
            ASSERT_NE(sig, nullptr);
            EXPECT_GE(r.args.size(), sig->required_count());
        }
    }
}

}  // namespace
}  // namespace tress::rib
