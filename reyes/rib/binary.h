// Decoding of the binary RIB encoding (RISpec 3.2 appendix C.2, "Binary encoding"): bytes with
// the high bit set introduce encoded tokens that may be mixed freely with ASCII text.
//   0200-0217  integers and fixed-point numbers: low 2 bits = byte count - 1, next 2 bits = bytes
//              after the radix point; signed, most significant byte first
//   0220-0237  string of length 0-15 (low nibble)      0240-0243  string, 1-4 byte length
//   0244 IEEE float32   0245 IEEE float64 (big-endian)
//   0246 c     a request defined with code c          0310-0313  float32 array, 1-4 byte count
//   0314 c s   define request code c as string s       0315-0316  define string index (1-2 bytes)
//   0317-0320  reference a defined string (1-2 byte index)         0377  end of RunProgram data
// This file decodes one such token from a byte range; the lexer owns the tables of defined
// requests and strings. Pure functions; thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace tress::rib {

enum class BinaryKind {
    number,          ///< `number` is set
    string,          ///< `text` points into the input
    float_array,     ///< `floats` were appended to the output vector
    request_ref,     ///< `code`: a previously defined request
    define_request,  ///< `code`: the next (string) token names request `code`
    define_string,   ///< `code`: the next (string) token is defined string `code`
    string_ref,      ///< `code`: a previously defined string
    end_marker,      ///< 0377, ignored
    truncated,       ///< the input ends inside the token
    bad,             ///< a reserved code
};

struct BinaryToken {
    BinaryKind kind = BinaryKind::bad;
    double number = 0.0;
    std::string_view text;
    uint32_t code = 0;
    size_t float_count = 0;
    size_t length = 0;  ///< bytes consumed, including the code byte
};

/// True for the bytes that start a binary token (0200-0377).
inline bool is_binary_byte(unsigned char c) {
    return c >= 0x80;
}

/// Decodes the token starting at `p` (which must be a binary byte). Float arrays are appended
/// to `floats`.
BinaryToken decode_binary(const unsigned char* p, const unsigned char* end,
                          std::vector<float>& floats);

}  // namespace tress::rib
