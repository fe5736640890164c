// One parsed RIB request as the reader hands it to the scene builder: the request name, its
// positional arguments (already checked against the signature table in signatures.h) and its
// parameter list, all with source locations for diagnostics (RISpec 3.2 appendix C.2).
// Plain data; a handler receives it by const reference for the duration of one call.
#pragma once

#include <string>
#include <vector>

#include "reyes/rib/params.h"
#include "reyes/util/diagnostics.h"

namespace tress::rib {

/// A positional argument.
struct Arg {
    enum class Kind { number, string, number_array, string_array } kind = Kind::number;
    std::vector<float> numbers;
    std::vector<std::string> strings;
    /// For number arrays whose values are all integral (indices, counts): the same values as
    /// exact integers, so indices above 2^24 survive. Empty otherwise.
    std::vector<int> ints;
    SourceLoc loc;

    /// The value of a number argument (first element of an array; 0 if empty).
    float number() const { return numbers.empty() ? 0.0f : numbers[0]; }
    /// The value of a string argument (first element of a string array; "" if empty).
    const std::string& string() const {
        static const std::string k_empty;
        return strings.empty() ? k_empty : strings[0];
    }
    bool is_number() const { return kind == Kind::number; }
    bool is_string() const { return kind == Kind::string; }
};

struct Request {
    std::string name;
    SourceLoc loc;          ///< location of the request name
    std::vector<Arg> args;  ///< positional arguments, validated against the signature table
    ParamList params;
};

/// Receives each well-formed request, in file order, with ReadArchive expanded in place.
class RequestHandler {
  public:
    virtual ~RequestHandler() = default;
    virtual void handle(const Request& request) = 0;
};

}  // namespace tress::rib
