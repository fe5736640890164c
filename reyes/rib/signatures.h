// The table of RIB request signatures: for every request name, the kinds of its positional
// arguments (in RIB order, with the array lengths that the C binding passes explicitly left
// implicit, RISpec 3.2 appendix C.2; compare Aqsis' ri.xml) and whether a parameter list follows.
// The reader validates every request against this one table. Immutable; thread-safe.
#pragma once

#include <string_view>
#include <vector>

namespace tress::rib {

enum class ArgKind {
    number,         ///< one number (a one-element array is accepted)
    string,         ///< one string (a one-element array is accepted)
    number_array,   ///< a bracketed array of numbers, any length (binary float arrays too)
    string_array,   ///< a bracketed array of strings (a bare single string is accepted)
    fixed_numbers,  ///< exactly `count` numbers, bracketed or bare (Color, Transform, Bound)
    handle,         ///< a number or a string (light and object handles)
    basis,          ///< a basis name or a 16-number matrix
};

struct ArgSpec {
    std::string_view name;
    ArgKind kind = ArgKind::number;
    int count = 0;          ///< for fixed_numbers
    bool optional = false;  ///< this and all later arguments may be absent
};

struct Signature {
    std::string_view request;
    std::vector<ArgSpec> args;
    bool params = false;  ///< a parameter list follows the positional arguments
    /// Smallest number of positional arguments (those before the first optional one).
    size_t required_count() const;
};

/// nullptr for an unknown request name (names are case sensitive).
const Signature* find_signature(std::string_view request);

/// Every signature, for tests and documentation.
const std::vector<Signature>& all_signatures();

}  // namespace tress::rib
