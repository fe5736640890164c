// Encoders for the RIB tests: a binary RIB token writer (RISpec 3.2 appendix C.2), the binary
// twin of data/twin.rib written with it, and gzip compression of bytes with zlib.
#pragma once

#include <gtest/gtest.h>
#include <zlib.h>

#include <bit>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace tress::rib::test {

// Writes binary RIB tokens.
struct BinaryWriter {
    std::string bytes;
    void byte(int b) { bytes += static_cast<char>(static_cast<unsigned char>(b)); }
    void be(uint64_t v, int n) {
        for (int i = n - 1; i >= 0; --i) byte(static_cast<int>((v >> (8 * i)) & 0xff));
    }
    void ascii(std::string_view s) { bytes += s; }
    void string(std::string_view s) {
        if (s.size() < 16) {
            byte(0220 + static_cast<int>(s.size()));
        } else {
            byte(0240);
            be(s.size(), 1);
        }
        bytes += s;
    }
    void integer(int64_t v, int w) {
        byte(0200 + (w - 1));
        be(static_cast<uint64_t>(v), w);
    }
    void fixed(double v, int d, int w) {
        byte(0200 + 4 * d + (w - 1));
        be(static_cast<uint64_t>(static_cast<int64_t>(v * double(1 << (8 * d)))), w);
    }
    void float32(float f) {
        byte(0244);
        be(std::bit_cast<uint32_t>(f), 4);
    }
    void float64(double f) {
        byte(0245);
        be(std::bit_cast<uint64_t>(f), 8);
    }
    void floats(const std::vector<float>& v) {
        byte(0310);
        be(v.size(), 1);
        for (float f : v) be(std::bit_cast<uint32_t>(f), 4);
    }
    void define_request(int code, std::string_view name) {
        byte(0314);
        byte(code);
        string(name);
    }
    void request(int code) {
        byte(0246);
        byte(code);
    }
    void define_string(int index, std::string_view s) {
        byte(0315);
        byte(index);
        string(s);
    }
    void string_ref(int index) {
        byte(0317);
        byte(index);
    }
};

// The binary twin of data/twin.rib.
inline std::string binary_twin() {
    BinaryWriter w;
    w.ascii("##RenderMan RIB\n");
    w.define_request(1, "version");
    w.define_request(2, "Format");
    w.define_request(3, "Projection");
    w.define_request(4, "Translate");
    w.define_request(5, "Surface");
    w.define_request(6, "Curves");
    w.define_string(0, "P");
    w.define_string(1, "b-spline");
    w.request(1);
    w.float32(3.04f);
    w.request(2);
    w.integer(640, 2);
    w.integer(480, 2);
    w.integer(1, 1);
    w.request(3);
    w.string("perspective");
    w.string("fov");
    w.floats({45.0f});
    w.ascii("\nWorldBegin\n");
    w.request(4);
    w.integer(0, 1);
    w.fixed(0.0, 1, 2);
    w.fixed(5.5, 1, 2);  // 5.5 = 0x0580 / 256
    w.request(5);
    w.string("plastic");
    w.string("Kd");
    w.float64(0.75);
    w.string("string texturename");
    w.string("hair.tex");
    w.ascii("Basis ");
    w.string_ref(1);
    w.integer(1, 1);
    w.string_ref(1);
    w.integer(1, 4);
    w.request(6);
    w.string("cubic");
    w.ascii("[4 5]");
    w.string("nonperiodic");
    w.string_ref(0);
    w.floats(
        {0, 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 1, 0, 0, 1, 1, 0, 1, 2, 0, 1, 3, 0, 1, 4, -0.25f});
    w.string("constantwidth");
    w.float32(0.01f);
    w.ascii(" Sphere 1 -1 1 360\nWorldEnd\n");
    return w.bytes;
}

inline std::string gzip_bytes(std::string_view in) {
    z_stream z{};
    EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::string out(deflateBound(&z, in.size()) + 64, '\0');
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    z.avail_in = static_cast<uInt>(in.size());
    z.next_out = reinterpret_cast<Bytef*>(out.data());
    z.avail_out = static_cast<uInt>(out.size());
    EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
    out.resize(z.total_out);
    deflateEnd(&z);
    return out;
}

}  // namespace tress::rib::test
