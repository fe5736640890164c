// Bytes of a RIB input. The reader streams them: a ByteStream reads a file, pipe or device in
// pieces the caller asks for and inflates gzip (RFC 1952, detected by content: the magic bytes
// 1F 8B, whatever the file is called) with zlib a piece at a time, so a load never holds the
// whole file (docs/geometry.md, "Loading"). The whole-buffer helpers (ByteBuffer, gunzip,
// read_file_bytes) remain for tests and tools that want all of a file at once; a large buffer is
// 2 MB-aligned and asks for transparent huge pages. Thread-safety: one owner per object.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace tress::rib {

/// Bytes in memory (a file's contents or an inflated stream), owned until destruction. Large
/// buffers are 2 MB-aligned and ask for transparent huge pages. Move-only.
class ByteBuffer {
  public:
    std::string_view view() const { return {m_data.get(), m_size}; }
    size_t size() const { return m_size; }
    size_t capacity() const { return m_capacity; }
    char* data() { return m_data.get(); }
    /// Room for at least `capacity` bytes; the first size() bytes are kept.
    void reserve(size_t capacity);
    /// Sets the size (at most capacity()); bytes past the old size are whatever was written.
    void set_size(size_t size) { m_size = size; }
    void clear();

  private:
    struct Free {
        void operator()(char* p) const;
    };
    std::unique_ptr<char[], Free> m_data;
    size_t m_size = 0;
    size_t m_capacity = 0;
};

/// True when the bytes start with the gzip magic number 1F 8B.
bool is_gzip(std::string_view bytes);

enum class InflateStatus { ok, truncated, corrupt };

/// Inflates a gzip stream (several concatenated members are allowed). On `truncated` or
/// `corrupt`, `out` holds what could be decoded and `error` says why.
InflateStatus gunzip(std::string_view in, ByteBuffer& out, std::string& error);

/// Reads the whole of `path` (a regular file, pipe or device) into `out`. Returns false and sets
/// `error` (strerror text) when it cannot be read.
bool read_file_bytes(const std::string& path, ByteBuffer& out, std::string& error);

/// A sequential source of RIB bytes: a file, pipe or device (or bytes in memory), inflated when
/// it holds gzip. read() returns what it can, at most the bytes asked for; 0 means the end or a
/// failure (failed() and error() tell). After a gzip error the bytes decoded before it have been
/// returned, as gunzip() keeps them. Not copyable; not thread-safe.
class ByteStream {
  public:
    ByteStream();
    ~ByteStream();
    ByteStream(const ByteStream&) = delete;
    ByteStream& operator=(const ByteStream&) = delete;

    /// Opens `path` and looks at its first bytes to tell gzip from plain RIB. Returns false and
    /// sets `error` (strerror text) when it cannot be opened, is a directory or cannot be read.
    bool open(const std::string& path, std::string& error);
    /// A stream over `bytes` (which must outlive it), gzip detected the same way; every read
    /// returns at most `max_read` bytes, which lets tests imitate a pipe's short reads.
    void open_memory(std::string_view bytes, size_t max_read = SIZE_MAX);

    /// Copies up to `n` bytes of (inflated) RIB into `dst`; returns how many, 0 at the end.
    size_t read(char* dst, size_t n);
    bool gzip() const { return m_gzip; }
    /// True once reading stopped on an error: a truncated or corrupt gzip stream, or a read()
    /// failure; error() is the message.
    bool failed() const { return !m_error.empty(); }
    const std::string& error() const { return m_error; }

  private:
    struct Inflater;
    bool start(std::string& error);
    size_t read_raw(char* dst, size_t n);
    void fill_input(size_t want);
    size_t inflate_into(char* dst, size_t n);
    void fail(std::string message);

    int m_fd = -1;
    std::string_view m_memory;  // open_memory: the bytes not yet read
    size_t m_max_read = SIZE_MAX;
    bool m_raw_end = false;     // the file (or memory) has no more bytes
    bool m_done = false;        // read() returns 0 from now on
    bool m_gzip = false;
    std::unique_ptr<char[]> m_in;  // raw bytes read ahead: the magic check, then zlib's input
    size_t m_in_begin = 0, m_in_end = 0;
    std::unique_ptr<Inflater> m_inflater;
    std::string m_error;
};

/// Reads a whole file into `out`. Returns false and sets `error` (strerror text) when it cannot
/// be read.
bool read_whole_file(const std::string& path, std::string& out, std::string& error);

}  // namespace tress::rib
