// File reading and gzip inflation for RIB input.
#include "reyes/rib/source.h"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace tress::rib {

bool is_gzip(std::string_view bytes) {
    return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
           static_cast<unsigned char>(bytes[1]) == 0x8b;
}

InflateStatus gunzip(std::string_view in, std::string& out, std::string& error) {
    out.clear();
    z_stream z{};
    // 15 + 16: a gzip wrapper (not raw deflate or zlib).
    if (inflateInit2(&z, 15 + 16) != Z_OK) {
        error = "zlib could not be initialised";
        return InflateStatus::corrupt;
    }
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    z.avail_in = static_cast<uInt>(in.size());
    // The gzip trailer's ISIZE is the uncompressed size (mod 2^32) of the last member: a good
    // first guess, capped by deflate's largest ratio so a corrupt trailer cannot ask for gigabytes.
    size_t guess = in.size() * 4;
    if (in.size() >= 18) {
        const auto* t = reinterpret_cast<const unsigned char*>(in.data() + in.size() - 4);
        const size_t isize =
            size_t(t[0]) | size_t(t[1]) << 8 | size_t(t[2]) << 16 | size_t(t[3]) << 24;
        guess = std::min(isize + 1, in.size() * 1032);
    }
    out.resize(std::max<size_t>(guess, 4096));
    size_t produced = 0;
    InflateStatus status = InflateStatus::ok;
    for (;;) {
        if (produced == out.size()) out.resize(out.size() * 2);
        z.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
        z.avail_out = static_cast<uInt>(out.size() - produced);
        const int rc = inflate(&z, Z_NO_FLUSH);
        produced = out.size() - z.avail_out;
        if (rc == Z_STREAM_END) {
            // Another gzip member may follow (concatenated streams, as `cat a.gz b.gz`).
            if (z.avail_in > 0 &&
                is_gzip(std::string_view(reinterpret_cast<const char*>(z.next_in), z.avail_in))) {
                inflateReset(&z);
                continue;
            }
            break;
        }
        if (rc == Z_OK) continue;
        if (rc == Z_BUF_ERROR) {
            if (z.avail_out == 0) continue;  // output full: grow and go on
            // No progress with room to write: the input ran out before the stream's end.
            error = "the compressed data ends early (truncated gzip file)";
            status = InflateStatus::truncated;
            break;
        }
        error = std::string("corrupt gzip data (") + (z.msg ? z.msg : "zlib error") + ")";
        status = InflateStatus::corrupt;
        break;
    }
    inflateEnd(&z);
    out.resize(produced);
    return status;
}

bool read_whole_file(const std::string& path, std::string& out, std::string& error) {
    std::unique_ptr<FILE, int (*)(FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
    if (!f) {
        error = std::strerror(errno);
        return false;
    }
    out.clear();
    char buffer[1 << 16];
    size_t n;
    while ((n = std::fread(buffer, 1, sizeof buffer, f.get())) > 0) out.append(buffer, n);
    if (std::ferror(f.get())) {
        error = std::strerror(errno);
        return false;
    }
    return true;
}

}  // namespace tress::rib
