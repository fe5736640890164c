// Bytes of a RIB input: brings a file into memory and inflates gzip streams (RFC 1952, detected
// by content: the magic bytes 1F 8B, whatever the file is called) with zlib. A file is read with
// one read() per megabyte into a buffer sized up front; a large buffer is 2 MB-aligned and asks
// for transparent huge pages, since faulting its 4 KB pages in one by one cost more than the
// read itself (docs/geometry.md, "Loading"). Thread-safe (a ByteBuffer has one owner).
#pragma once

#include <cstddef>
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

/// Reads a whole file into `out`. Returns false and sets `error` (strerror text) when it cannot
/// be read.
bool read_whole_file(const std::string& path, std::string& out, std::string& error);

}  // namespace tress::rib
