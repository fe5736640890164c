// Bytes of a RIB input: reads a file into memory and inflates gzip streams (RFC 1952, detected
// by content: the magic bytes 1F 8B, whatever the file is called) with zlib. Thread-safe.
#pragma once

#include <string>
#include <string_view>

namespace tress::rib {

/// True when the bytes start with the gzip magic number 1F 8B.
bool is_gzip(std::string_view bytes);

enum class InflateStatus { ok, truncated, corrupt };

/// Inflates a gzip stream (several concatenated members are allowed). On `truncated` or
/// `corrupt`, `out` holds what could be decoded and `error` says why.
InflateStatus gunzip(std::string_view in, std::string& out, std::string& error);

/// Reads a whole file. Returns false and sets `error` (strerror text) when it cannot be read.
bool read_whole_file(const std::string& path, std::string& out, std::string& error);

}  // namespace tress::rib
