// Parameter declarations of the RIB format (RISpec 3.2 section 3 and appendix C.2): a storage
// class, a value type and an array size for each parameter name. Names come from three places:
// the predeclared RISpec table (P, N, Cs, st, width, the standard shader and light parameters),
// `Declare "name" "class type[n]"` requests, and inline declarations written in the parameter
// token itself ("uniform float width"). This file parses declaration strings and keeps the
// table. Not thread-safe: one table belongs to one Reader.
#pragma once

#include <string>
#include <string_view>
#include <unordered_map>

namespace tress::rib {

enum class StorageClass { constant, uniform, varying, vertex, facevarying, facevertex };
enum class ValueType { float_, integer, string, point, vector, normal, color, hpoint, matrix };

/// The declared shape of one parameter.
struct Declaration {
    StorageClass storage = StorageClass::uniform;
    ValueType type = ValueType::float_;
    int array_size = 1;  ///< "float[2]" -> 2
    std::string name;
    bool inferred = false;  ///< undeclared name: type guessed from the values
    /// "reference color Kd" (RenderMan RIS): the value is a connection string such as
    /// "pattern:resultRGB", so `type` is string and `referenced` keeps the declared type.
    bool reference = false;
    ValueType referenced = ValueType::string;

    /// Numbers (or strings) per element: point/vector/normal/color 3, hpoint 4, matrix 16,
    /// else 1; times array_size.
    int floats_per_element() const;
};

const char* to_string(StorageClass storage);
const char* to_string(ValueType type);
/// "varying color", "facevarying float[2]".
std::string describe(const Declaration& decl);

/// Parses "[class] [reference] [type] ['[' n ']'] [name]". With `require_name` the name is
/// mandatory (inline declarations), otherwise it must be absent (Declare's second argument). On
/// failure returns false and sets `error` to a message for the user. A text with no class and no
/// type is not a declaration: the caller treats it as a plain name.
bool parse_declaration(std::string_view text, bool require_name, Declaration& out,
                       std::string& error);

/// True when the token holds more than a bare name, i.e. must be parsed as an inline
/// declaration ("uniform float width" but not "width").
bool looks_like_inline_declaration(std::string_view token);

/// Predeclared names plus everything given to Declare.
class DeclarationTable {
  public:
    DeclarationTable();
    /// nullptr when the name was never declared.
    const Declaration* find(std::string_view name) const;
    void declare(const Declaration& decl);

  private:
    struct Hash {
        using is_transparent = void;
        size_t operator()(std::string_view s) const { return std::hash<std::string_view>{}(s); }
    };
    std::unordered_map<std::string, Declaration, Hash, std::equal_to<>> m_table;
};

}  // namespace tress::rib
