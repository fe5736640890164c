// A bounded window over a ByteStream (source.h): the part of a RIB input the lexer can see. The
// lexer scans the window in place and asks for a refill, between tokens, when it reaches the
// window's end: the bytes from a given point on (the start of the token in progress, or nothing)
// move to the front and new bytes are read after them. When what is kept fills the whole window
// (a token longer than it) the window doubles; it returns to its base size once the bytes kept
// fit again. So a load holds a window of a fixed size (1 MB by default) instead of the file, and
// the memory is reused, faulted in once (docs/geometry.md, "Loading"). Not thread-safe.
#pragma once

#include <cstddef>
#include <memory>

#include "reyes/rib/source.h"

namespace tress::rib {

class ByteWindow {
  public:
    /// Bytes the window holds unless a single token needs more.
    static constexpr size_t k_default_size = size_t(1) << 20;

    /// `source` must outlive the window. `size` (at least 1 byte) is the base capacity; the
    /// window is empty until the first refill().
    explicit ByteWindow(ByteStream& source, size_t size = k_default_size);

    const char* begin() const { return m_data.get(); }
    const char* end() const { return m_data.get() + m_size; }
    /// Offset in the stream of begin(): the bytes dropped so far.
    size_t offset() const { return m_offset; }
    /// True once the source has no more bytes (a read returned nothing).
    bool at_end() const { return m_at_end; }
    size_t capacity() const { return m_capacity; }

    /// Drops the bytes before `keep` (a pointer into [begin(), end()]), moves the rest to the
    /// front and reads more after them, growing the window when the kept bytes fill it. Returns
    /// false when nothing was added (the source is at its end). Pointers into the window are
    /// invalid afterwards: the kept bytes start at begin().
    bool refill(const char* keep);

  private:
    ByteStream& m_source;
    std::unique_ptr<char[]> m_data;
    size_t m_size = 0;
    size_t m_capacity = 0;
    size_t m_base;
    size_t m_offset = 0;
    bool m_at_end = false;
};

}  // namespace tress::rib
