// The three encodings of one scene decode to the same requests: ASCII, gzip (made by the gzip
// tool and by zlib here) and binary RIB (RISpec appendix C.2, written by the encoder in
// rib_encode_util.h, mixed with ASCII). Also: the binary decoder token by token, and truncated
// gzip and binary files reporting located errors after keeping what they could read.
#include <gtest/gtest.h>
#include <zlib.h>

#include <bit>
#include <cstdio>
#include <filesystem>

#include "reyes/rib/binary.h"
#include "reyes/rib/source.h"
#include "rib_encode_util.h"
#include "rib_test_util.h"

namespace tress::rib {
namespace {

using test::binary_twin;
using test::BinaryWriter;
using test::gzip_bytes;
using test::Recorder;

std::string temp_file(const std::string& name, std::string_view bytes) {
    const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "tress_rib_enc";
    std::filesystem::create_directories(dir);
    const std::string path = (dir / name).string();
    FILE* f = std::fopen(path.c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
    return path;
}

std::vector<std::string> read_dump(const std::string& path, test::Quiet& d, bool expect_ok = true) {
    Reader reader(d);
    Recorder rec;
    EXPECT_EQ(reader.read_file(path, rec), expect_ok)
        << path << ": " << testing::PrintToString(test::messages(d));
    return test::dump_all(rec.requests);
}

TEST(RibEncoding, AsciiTwinIsWhatWeExpect) {
    test::Quiet d;
    const auto ascii = read_dump(test::data_path("twin.rib"), d);
    ASSERT_EQ(ascii.size(), 10u);
    EXPECT_EQ(ascii[1], "Format 0:640, 0:480, 0:1,");
    EXPECT_EQ(ascii[4], "Translate 0:0, 0:0, 0:5.5,");
    EXPECT_EQ(ascii[5],
              "Surface 1:\"plastic\", Kd(uniform float)=0.75  "
              "texturename(uniform string)=\"hair.tex\" ");
}

TEST(RibEncoding, GzipFromTheGzipToolDecodesToTheAsciiTwin) {
    test::Quiet d;
    EXPECT_EQ(read_dump(test::data_path("twin.rib.gz"), d),
              read_dump(test::data_path("twin.rib"), d));
}

TEST(RibEncoding, GzipIsDetectedByContentNotName) {
    std::string text;
    std::string why;
    ASSERT_TRUE(read_whole_file(test::data_path("twin.rib"), text, why));
    test::Quiet d;
    const std::string path = temp_file("compressed_but_named.rib", gzip_bytes(text));
    EXPECT_EQ(read_dump(path, d), read_dump(test::data_path("twin.rib"), d));
}

TEST(RibEncoding, BinaryTwinDecodesToTheAsciiTwin) {
    test::Quiet d;
    const std::string path = temp_file("twin_binary.rib", binary_twin());
    EXPECT_EQ(read_dump(path, d), read_dump(test::data_path("twin.rib"), d));
}

TEST(RibEncoding, GzippedBinaryDecodesToTheAsciiTwin) {
    test::Quiet d;
    const std::string path = temp_file("twin_binary.rib.gz", gzip_bytes(binary_twin()));
    EXPECT_EQ(read_dump(path, d), read_dump(test::data_path("twin.rib"), d));
}

TEST(RibEncoding, DecoderNumbersStringsAndArrays) {
    std::vector<float> floats;
    auto decode = [&](const BinaryWriter& w) {
        const auto* p = reinterpret_cast<const unsigned char*>(w.bytes.data());
        return decode_binary(p, p + w.bytes.size(), floats);
    };
    BinaryWriter w;
    w.integer(-2, 1);
    BinaryToken t = decode(w);
    EXPECT_EQ(t.kind, BinaryKind::number);
    EXPECT_EQ(t.number, -2.0);
    EXPECT_EQ(t.length, 2u);
    w = {};
    w.integer(-100000, 3);
    EXPECT_EQ(decode(w).number, -100000.0);
    w = {};
    w.fixed(-1.25, 1, 2);  // two bytes, one after the radix point
    EXPECT_EQ(decode(w).number, -1.25);
    w = {};
    w.fixed(3.0 + 1.0 / 65536.0, 2, 3);
    EXPECT_EQ(decode(w).number, 3.0 + 1.0 / 65536.0);
    w = {};
    w.float64(-1e-300);
    EXPECT_EQ(decode(w).number, -1e-300);
    w = {};
    w.string("");
    t = decode(w);
    EXPECT_EQ(t.kind, BinaryKind::string);
    EXPECT_EQ(t.text, "");
    w = {};
    w.string("a string longer than fifteen");
    EXPECT_EQ(decode(w).text, "a string longer than fifteen");
    w = {};
    w.floats({1.5f, -2.0f});
    t = decode(w);
    EXPECT_EQ(t.kind, BinaryKind::float_array);
    EXPECT_EQ(floats, (std::vector<float>{1.5f, -2.0f}));
    EXPECT_EQ(t.length, 1u + 1u + 8u);
    w = {};
    w.byte(0250);  // reserved
    EXPECT_EQ(decode(w).kind, BinaryKind::bad);
    w = {};
    w.byte(0244);
    w.byte(0x40);  // a float cut short
    EXPECT_EQ(decode(w).kind, BinaryKind::truncated);
    w = {};
    w.byte(0313);
    w.be(0xffffffffu, 4);  // a float array claiming 4 billion values
    EXPECT_EQ(decode(w).kind, BinaryKind::truncated);
}

TEST(RibEncoding, TruncatedGzipKeepsWhatItReadAndReportsTheEnd) {
    std::string text;
    std::string why;
    ASSERT_TRUE(read_whole_file(test::data_path("twin.rib"), text, why));
    std::string gz = gzip_bytes(text);
    gz.resize(gz.size() / 2);
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    const std::string path = temp_file("cut.rib.gz", gz);
    EXPECT_FALSE(reader.read_file(path, rec));
    EXPECT_GE(rec.requests.size(), 2u);  // the start of the file still came through
    const auto msgs = test::messages(d);
    ASSERT_FALSE(msgs.empty());
    EXPECT_NE(msgs.back().find("error: the compressed data ends early (truncated gzip file)"),
              std::string::npos)
        << msgs.back();
    EXPECT_EQ(msgs.back().rfind(path + ":", 0), 0u);
}

TEST(RibEncoding, CorruptGzipIsAnError) {
    std::string gz = gzip_bytes("WorldBegin WorldEnd");
    gz[gz.size() - 8] = static_cast<char>(gz[gz.size() - 8] ^ 0x5a);  // break the CRC-32
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_FALSE(reader.read_file(temp_file("corrupt.rib.gz", gz), rec));
    const auto msgs = test::messages(d);
    ASSERT_FALSE(msgs.empty());
    EXPECT_NE(msgs.back().find("error: corrupt gzip data (incorrect data check)"),
              std::string::npos)
        << msgs.back();
    EXPECT_EQ(rec.names(), (std::vector<std::string>{"WorldBegin", "WorldEnd"}));
}

TEST(RibEncoding, TruncatedAndBadBinaryTokens) {
    BinaryWriter w;
    w.ascii("Sphere 1 -1 1 360\n");
    w.define_request(7, "Translate");
    w.request(9);  // never defined
    w.ascii(" 1 2 3\n");
    w.byte(0251);  // reserved code
    w.ascii("\nDisk 0 1 360\n");
    w.request(7);
    w.string_ref(5);  // never defined
    w.ascii("\nPolygon \"P\" ");
    w.floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    w.bytes.resize(w.bytes.size() - 3);  // cut inside the float array
    test::Quiet d;
    Reader reader(d);
    Recorder rec;
    EXPECT_FALSE(reader.read_string(w.bytes, "bin.rib", rec));
    EXPECT_EQ(rec.names(), (std::vector<std::string>{"Sphere", "Disk"}));
    // Columns count bytes: the definition of code 7 takes 12 bytes on line 2.
    EXPECT_EQ(test::messages(d),
              (std::vector<std::string>{
                  "bin.rib:2:13: error: binary request code 9 is not defined",
                  "bin.rib:3:1: error: invalid binary token \\251",
                  "bin.rib:5:3: error: binary string 5 is not defined [Translate]",
                  "bin.rib:6:13: error: binary token \\310 is cut off by the end of the file "
                  "[Polygon]"}));
}

}  // namespace
}  // namespace tress::rib
