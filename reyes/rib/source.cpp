// RIB input bytes: the streamed reader (plain and gzip) and the whole-buffer helpers.
#include "reyes/rib/source.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>

namespace tress::rib {

bool is_gzip(std::string_view bytes) {
    return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
           static_cast<unsigned char>(bytes[1]) == 0x8b;
}

InflateStatus gunzip(std::string_view in, ByteBuffer& out, std::string& error) {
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
    out.reserve(std::max<size_t>(guess, 4096));
    size_t produced = 0;
    InflateStatus status = InflateStatus::ok;
    for (;;) {
        if (produced == out.capacity()) out.reserve(out.capacity() * 2);
        // zlib counts in 32 bits: hand it at most 1 GB at a time.
        const size_t room = std::min<size_t>(out.capacity() - produced, size_t(1) << 30);
        z.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
        z.avail_out = static_cast<uInt>(room);
        const int rc = inflate(&z, Z_NO_FLUSH);
        produced += room - z.avail_out;
        out.set_size(produced);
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
    out.set_size(produced);
    return status;
}

namespace {

constexpr size_t k_huge_page = size_t(2) << 20;

/// Opens `path` for reading and fills `st`: the descriptor, or -1 with `error` set (a directory
/// is EISDIR). The caller closes the descriptor.
int open_for_reading(const std::string& path, struct stat& st, std::string& error) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        error = std::strerror(errno);
        return -1;
    }
    const int status = fstat(fd, &st) != 0 ? errno : S_ISDIR(st.st_mode) ? EISDIR : 0;
    if (status != 0) {
        ::close(fd);
        error = std::strerror(status);
        return -1;
    }
    return fd;
}

}  // namespace

void ByteBuffer::Free::operator()(char* p) const {
    std::free(p);
}

void ByteBuffer::reserve(size_t capacity) {
    if (capacity <= m_capacity) return;
    const bool huge = capacity >= k_huge_page;
    if (huge) capacity = (capacity + k_huge_page - 1) / k_huge_page * k_huge_page;
    char* p = static_cast<char*>(huge ? std::aligned_alloc(k_huge_page, capacity)
                                      : std::malloc(capacity));
    if (!p) throw std::bad_alloc();
    // A hint: the kernel may decline (THP off), and then this is an ordinary buffer.
    if (huge) madvise(p, capacity, MADV_HUGEPAGE);
    if (m_size) std::memcpy(p, m_data.get(), m_size);
    m_data.reset(p);
    m_capacity = capacity;
}

void ByteBuffer::clear() {
    m_data.reset();
    m_size = m_capacity = 0;
}

bool read_file_bytes(const std::string& path, ByteBuffer& out, std::string& error) {
    out.clear();
    struct stat st {};
    const int fd = open_for_reading(path, st, error);
    if (fd < 0) return false;
    struct Closer {
        int fd;
        ~Closer() { ::close(fd); }
    } closer{fd};
    // Regular files have a known size (one byte more sees the end in the first pass); pipes
    // and devices grow the buffer by doubling.
    constexpr size_t k_block = size_t(1) << 20;
    out.reserve(S_ISREG(st.st_mode) ? static_cast<size_t>(st.st_size) + 1 : k_block);
    for (;;) {
        if (out.size() == out.capacity()) out.reserve(2 * out.capacity());
        const size_t room = std::min(k_block, out.capacity() - out.size());
        const ssize_t n = ::read(fd, out.data() + out.size(), room);
        if (n < 0) {
            if (errno == EINTR) continue;
            error = std::strerror(errno);
            out.clear();
            return false;
        }
        if (n == 0) return true;
        out.set_size(out.size() + static_cast<size_t>(n));
    }
}

// ---- ByteStream ----

namespace {

// Raw bytes read ahead at a time: the gzip magic check, then zlib's input.
constexpr size_t k_input_block = size_t(256) << 10;

}  // namespace

struct ByteStream::Inflater {
    z_stream z{};
    bool initialised = false;
    ~Inflater() {
        if (initialised) inflateEnd(&z);
    }
};

ByteStream::ByteStream() = default;

ByteStream::~ByteStream() {
    if (m_fd >= 0) ::close(m_fd);
}

bool ByteStream::open(const std::string& path, std::string& error) {
    struct stat st {};
    const int fd = open_for_reading(path, st, error);
    if (fd < 0) return false;
    m_fd = fd;
    return start(error);
}

void ByteStream::open_memory(std::string_view bytes, size_t max_read) {
    m_memory = bytes;
    m_max_read = std::max<size_t>(max_read, 1);
    std::string ignored;
    start(ignored);
}

bool ByteStream::start(std::string& error) {
    m_in.reset(new char[k_input_block]);
    // Enough bytes to see the gzip magic, even from a pipe that hands them over one at a time.
    fill_input(2);
    if (failed()) {
        error = m_error;
        return false;
    }
    m_gzip = is_gzip(std::string_view(m_in.get() + m_in_begin, m_in_end - m_in_begin));
    if (!m_gzip) return true;
    m_inflater = std::make_unique<Inflater>();
    // 15 + 16: a gzip wrapper (not raw deflate or zlib).
    if (inflateInit2(&m_inflater->z, 15 + 16) != Z_OK) {
        fail("zlib could not be initialised");
        return true;  // reported where the (empty) input ends, like a corrupt stream
    }
    m_inflater->initialised = true;
    return true;
}

void ByteStream::fail(std::string message) {
    m_error = std::move(message);
    m_done = true;
}

size_t ByteStream::read_raw(char* dst, size_t n) {
    if (m_raw_end || n == 0) return 0;
    if (m_fd < 0) {
        const size_t k = std::min({n, m_max_read, m_memory.size()});
        if (k) std::memcpy(dst, m_memory.data(), k);
        m_memory.remove_prefix(k);
        m_raw_end = m_memory.empty();
        return k;
    }
    for (;;) {
        const ssize_t got = ::read(m_fd, dst, n);
        if (got < 0 && errno == EINTR) continue;
        if (got < 0) {
            fail(std::string("read error: ") + std::strerror(errno));
            m_raw_end = true;
            return 0;
        }
        if (got == 0) m_raw_end = true;
        return static_cast<size_t>(got);
    }
}

void ByteStream::fill_input(size_t want) {
    if (m_in_end - m_in_begin >= want || m_raw_end) return;
    std::memmove(m_in.get(), m_in.get() + m_in_begin, m_in_end - m_in_begin);
    m_in_end -= m_in_begin;
    m_in_begin = 0;
    while (m_in_end < want && !m_raw_end)
        m_in_end += read_raw(m_in.get() + m_in_end, k_input_block - m_in_end);
}

size_t ByteStream::read(char* dst, size_t n) {
    if (m_done || n == 0) return 0;
    if (m_gzip) return inflate_into(dst, n);
    // Plain bytes: first what the magic check read ahead, then straight from the file.
    if (m_in_begin < m_in_end) {
        const size_t k = std::min(n, m_in_end - m_in_begin);
        std::memcpy(dst, m_in.get() + m_in_begin, k);
        m_in_begin += k;
        return k;
    }
    const size_t k = read_raw(dst, n);
    if (k == 0) m_done = true;
    return k;
}

size_t ByteStream::inflate_into(char* dst, size_t n) {
    z_stream& z = m_inflater->z;
    // zlib counts in 32 bits: hand it at most 1 GB at a time.
    const size_t room = std::min<size_t>(n, size_t(1) << 30);
    z.next_out = reinterpret_cast<Bytef*>(dst);
    z.avail_out = static_cast<uInt>(room);
    for (;;) {
        if (m_in_begin == m_in_end) fill_input(1);
        const size_t in_before = m_in_end - m_in_begin;
        z.next_in = reinterpret_cast<Bytef*>(m_in.get() + m_in_begin);
        z.avail_in = static_cast<uInt>(in_before);
        const int rc = inflate(&z, Z_NO_FLUSH);
        m_in_begin = m_in_end - z.avail_in;
        const size_t produced = room - z.avail_out;
        if (rc == Z_STREAM_END) {
            // Another gzip member may follow (concatenated streams, as `cat a.gz b.gz`); any
            // other trailing bytes are ignored.
            fill_input(2);
            if (is_gzip(std::string_view(m_in.get() + m_in_begin, m_in_end - m_in_begin))) {
                inflateReset(&z);
                if (produced == room) return produced;
                continue;
            }
            m_done = true;
            return produced;
        }
        if (rc == Z_OK) {
            if (produced > 0) return produced;
            continue;
        }
        if (rc == Z_BUF_ERROR && z.avail_in == in_before && produced == 0) {
            if (m_in_begin == m_in_end && m_raw_end) {
                // No progress with room to write: the input ran out before the stream's end.
                fail("the compressed data ends early (truncated gzip file)");
                return 0;
            }
            if (m_in_begin == m_in_end) continue;  // more input is on its way
        }
        fail(std::string("corrupt gzip data (") + (z.msg ? z.msg : "zlib error") + ")");
        return produced;
    }
}

bool read_whole_file(const std::string& path, std::string& out, std::string& error) {
    ByteBuffer bytes;
    if (!read_file_bytes(path, bytes, error)) return false;
    out.assign(bytes.view());
    return true;
}

}  // namespace tress::rib
