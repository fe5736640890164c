// The lexer's window over a byte stream: compaction, growth for long tokens, refills.
#include "reyes/rib/window.h"

#include <algorithm>
#include <cstring>

namespace tress::rib {

ByteWindow::ByteWindow(ByteStream& source, size_t size)
    : m_source(source), m_base(std::max<size_t>(size, 1)) {}

bool ByteWindow::refill(const char* keep) {
    const size_t kept = static_cast<size_t>(end() - keep);
    const size_t dropped = static_cast<size_t>(keep - begin());
    m_offset += dropped;
    if (m_at_end) {
        // Nothing more will come; keep the bytes where they are (the caller re-points).
        if (dropped) std::memmove(m_data.get(), keep, kept);
        m_size = kept;
        return false;
    }
    // A new buffer when there is none, when the kept bytes fill the window (double it), or when
    // a grown window is no longer needed (back to the base size).
    size_t capacity = m_capacity;
    if (capacity == 0) capacity = m_base;
    if (kept == capacity) capacity *= 2;
    if (capacity > m_base && kept <= m_base / 2) capacity = m_base;
    if (capacity != m_capacity) {
        std::unique_ptr<char[]> data(new char[capacity]);
        if (kept) std::memcpy(data.get(), keep, kept);
        m_data = std::move(data);
        m_capacity = capacity;
    } else if (dropped && kept) {
        std::memmove(m_data.get(), keep, kept);
    }
    m_size = kept;
    const size_t n = m_source.read(m_data.get() + m_size, m_capacity - m_size);
    if (n == 0) {
        m_at_end = true;
        return false;
    }
    m_size += n;
    return true;
}

}  // namespace tress::rib
