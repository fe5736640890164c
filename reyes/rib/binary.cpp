// Binary RIB token decoding (RISpec 3.2 appendix C.2).
#include "reyes/rib/binary.h"

#include <bit>
#include <cstring>

namespace tress::rib {

namespace {

uint64_t read_unsigned(const unsigned char* p, int bytes) {
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
    return v;
}

float read_float32(const unsigned char* p) {
    const uint32_t bits = static_cast<uint32_t>(read_unsigned(p, 4));
    return std::bit_cast<float>(bits);
}

double read_float64(const unsigned char* p) {
    return std::bit_cast<double>(read_unsigned(p, 8));
}

}  // namespace

BinaryToken decode_binary(const unsigned char* p, const unsigned char* end,
                          std::vector<float>& floats) {
    BinaryToken t;
    const unsigned char c = p[0];
    const size_t avail = static_cast<size_t>(end - p) - 1;  // bytes after the code
    auto need = [&](size_t n) {
        if (avail >= n) return true;
        t.kind = BinaryKind::truncated;
        return false;
    };
    if (c <= 0217) {
        // Integer (d = 0) or fixed point with d bytes after the radix point.
        const int w = (c & 3) + 1;
        const int d = (c >> 2) & 3;
        if (!need(static_cast<size_t>(w))) return t;
        uint64_t u = read_unsigned(p + 1, w);
        const uint64_t sign_bit = uint64_t(1) << (8 * w - 1);
        const int64_t v = (u & sign_bit)
                              ? static_cast<int64_t>(u) - static_cast<int64_t>(sign_bit << 1)
                              : static_cast<int64_t>(u);
        t.kind = BinaryKind::number;
        t.number = static_cast<double>(v) / static_cast<double>(uint64_t(1) << (8 * d));
        t.length = 1 + static_cast<size_t>(w);
    } else if (c <= 0237) {
        const size_t n = c & 0x0f;
        if (!need(n)) return t;
        t.kind = BinaryKind::string;
        t.text = std::string_view(reinterpret_cast<const char*>(p + 1), n);
        t.length = 1 + n;
    } else if (c <= 0243) {
        const int w = (c & 3) + 1;
        if (!need(static_cast<size_t>(w))) return t;
        const uint64_t n = read_unsigned(p + 1, w);
        if (!need(static_cast<size_t>(w) + n)) return t;
        t.kind = BinaryKind::string;
        t.text = std::string_view(reinterpret_cast<const char*>(p + 1 + w), n);
        t.length = 1 + static_cast<size_t>(w) + n;
    } else if (c == 0244) {
        if (!need(4)) return t;
        t.kind = BinaryKind::number;
        t.number = read_float32(p + 1);
        t.length = 5;
    } else if (c == 0245) {
        if (!need(8)) return t;
        t.kind = BinaryKind::number;
        t.number = read_float64(p + 1);
        t.length = 9;
    } else if (c == 0246) {
        if (!need(1)) return t;
        t.kind = BinaryKind::request_ref;
        t.code = p[1];
        t.length = 2;
    } else if (c >= 0310 && c <= 0313) {
        const int w = (c & 3) + 1;
        if (!need(static_cast<size_t>(w))) return t;
        const uint64_t n = read_unsigned(p + 1, w);
        if (n > avail / 4 || !need(static_cast<size_t>(w) + 4 * n)) {
            t.kind = BinaryKind::truncated;
            return t;
        }
        const unsigned char* q = p + 1 + w;
        const size_t first = floats.size();
        floats.resize(first + n);
        for (size_t i = 0; i < n; ++i) floats[first + i] = read_float32(q + 4 * i);
        t.kind = BinaryKind::float_array;
        t.float_count = n;
        t.length = 1 + static_cast<size_t>(w) + 4 * n;
    } else if (c == 0314) {
        if (!need(1)) return t;
        t.kind = BinaryKind::define_request;
        t.code = p[1];
        t.length = 2;
    } else if (c == 0315 || c == 0316) {
        const int w = c - 0315 + 1;
        if (!need(static_cast<size_t>(w))) return t;
        t.kind = BinaryKind::define_string;
        t.code = static_cast<uint32_t>(read_unsigned(p + 1, w));
        t.length = 1 + static_cast<size_t>(w);
    } else if (c == 0317 || c == 0320) {
        const int w = c - 0317 + 1;
        if (!need(static_cast<size_t>(w))) return t;
        t.kind = BinaryKind::string_ref;
        t.code = static_cast<uint32_t>(read_unsigned(p + 1, w));
        t.length = 1 + static_cast<size_t>(w);
    } else if (c == 0377) {
        t.kind = BinaryKind::end_marker;
        t.length = 1;
    } else {
        t.kind = BinaryKind::bad;
        t.length = 1;
    }
    return t;
}

}  // namespace tress::rib
