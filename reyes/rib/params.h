// A RIB parameter list: the "token" [values] pairs that follow a request's positional arguments
// (RISpec 3.2 section 3.1 and appendix C.2). Each Param carries its resolved Declaration, its
// values and the location of its name, so the scene builder can look parameters up by name,
// read them with a type, and report the ones it never used. Read-only after parsing; `find`
// marks parameters used through a mutable flag, so one list must not be read from two threads.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "reyes/rib/declarations.h"
#include "reyes/util/diagnostics.h"
#include "reyes/util/math.h"

namespace tress::rib {

/// One parameter: its declaration and its values.
struct Param {
    Declaration decl;
    std::vector<float> floats;         ///< numeric values (integers too, converted)
    std::vector<int> ints;             ///< filled when decl.type == integer
    std::vector<std::string> strings;  ///< filled when decl.type == string
    SourceLoc loc;                     ///< location of the parameter's name token
    mutable bool used = false;         ///< set by ParamList::find

    /// Numbers or strings given.
    size_t value_count() const {
        return decl.type == ValueType::string ? strings.size() : floats.size();
    }
    /// value_count() / floats_per_element().
    size_t element_count() const {
        const int n = decl.floats_per_element();
        return n > 0 ? value_count() / static_cast<size_t>(n) : 0;
    }
};

class ParamList {
  public:
    /// Exact name match (the bare name, without any inline declaration); marks it used.
    const Param* find(std::string_view name) const;
    /// The first value of a numeric parameter.
    std::optional<float> get_float(std::string_view name) const;
    /// The first value, when it is integral (float values that are whole numbers are accepted).
    std::optional<int> get_int(std::string_view name) const;
    std::optional<std::string> get_string(std::string_view name) const;
    /// Three values, or one value replicated to three.
    std::optional<Color3f> get_color(std::string_view name) const;
    /// Three values.
    std::optional<Vec3f> get_point(std::string_view name) const;

    const std::vector<Param>& all() const { return m_params; }
    /// Parameters never find()-ed, for "unused parameter" warnings.
    std::vector<const Param*> unused() const;

    bool empty() const { return m_params.empty(); }
    size_t size() const { return m_params.size(); }
    void clear() { m_params.clear(); }
    /// Adds a parameter; a later one with the same name replaces the earlier.
    Param& add(Param param);

  private:
    std::vector<Param> m_params;
};

}  // namespace tress::rib
