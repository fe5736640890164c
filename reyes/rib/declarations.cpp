// Declaration strings and the predeclared RISpec table (RISpec 3.2 table 3.4 and the standard
// shader parameter lists of appendix A).
#include "reyes/rib/declarations.h"

#include <fmt/format.h>

#include <charconv>
#include <vector>

namespace tress::rib {

namespace {

bool is_space(char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

// Splits a declaration into words; '[' and ']' are words of their own.
std::vector<std::string_view> split_words(std::string_view s) {
    std::vector<std::string_view> words;
    size_t i = 0;
    while (i < s.size()) {
        if (is_space(s[i])) {
            ++i;
        } else if (s[i] == '[' || s[i] == ']') {
            words.push_back(s.substr(i, 1));
            ++i;
        } else {
            const size_t start = i;
            while (i < s.size() && !is_space(s[i]) && s[i] != '[' && s[i] != ']') ++i;
            words.push_back(s.substr(start, i - start));
        }
    }
    return words;
}

bool parse_class(std::string_view w, StorageClass& out) {
    static constexpr std::pair<std::string_view, StorageClass> k_classes[] = {
        {"constant", StorageClass::constant},       {"uniform", StorageClass::uniform},
        {"varying", StorageClass::varying},         {"vertex", StorageClass::vertex},
        {"facevarying", StorageClass::facevarying}, {"facevertex", StorageClass::facevertex}};
    for (const auto& [name, value] : k_classes)
        if (w == name) return out = value, true;
    return false;
}

bool parse_type(std::string_view w, ValueType& out) {
    static constexpr std::pair<std::string_view, ValueType> k_types[] = {
        {"float", ValueType::float_},  {"integer", ValueType::integer},
        {"int", ValueType::integer},   {"string", ValueType::string},
        {"point", ValueType::point},   {"vector", ValueType::vector},
        {"normal", ValueType::normal}, {"color", ValueType::color},
        {"hpoint", ValueType::hpoint}, {"matrix", ValueType::matrix}};
    for (const auto& [name, value] : k_types)
        if (w == name) return out = value, true;
    return false;
}

}  // namespace

int Declaration::floats_per_element() const {
    int n = 1;
    switch (type) {
        case ValueType::point:
        case ValueType::vector:
        case ValueType::normal:
        case ValueType::color:
            n = 3;
            break;
        case ValueType::hpoint:
            n = 4;
            break;
        case ValueType::matrix:
            n = 16;
            break;
        default:
            break;
    }
    return n * array_size;
}

const char* to_string(StorageClass storage) {
    switch (storage) {
        case StorageClass::constant:
            return "constant";
        case StorageClass::uniform:
            return "uniform";
        case StorageClass::varying:
            return "varying";
        case StorageClass::vertex:
            return "vertex";
        case StorageClass::facevarying:
            return "facevarying";
        case StorageClass::facevertex:
            return "facevertex";
    }
    return "?";
}

const char* to_string(ValueType type) {
    switch (type) {
        case ValueType::float_:
            return "float";
        case ValueType::integer:
            return "integer";
        case ValueType::string:
            return "string";
        case ValueType::point:
            return "point";
        case ValueType::vector:
            return "vector";
        case ValueType::normal:
            return "normal";
        case ValueType::color:
            return "color";
        case ValueType::hpoint:
            return "hpoint";
        case ValueType::matrix:
            return "matrix";
    }
    return "?";
}

std::string describe(const Declaration& decl) {
    if (decl.array_size == 1)
        return fmt::format("{} {}", to_string(decl.storage), to_string(decl.type));
    return fmt::format("{} {}[{}]", to_string(decl.storage), to_string(decl.type), decl.array_size);
}

bool looks_like_inline_declaration(std::string_view token) {
    for (char c : token)
        if (is_space(c) || c == '[') return true;
    return false;
}

bool parse_declaration(std::string_view text, bool require_name, Declaration& out,
                       std::string& error) {
    const std::vector<std::string_view> words = split_words(text);
    size_t i = 0;
    Declaration decl;
    bool has_type = false;
    if (i < words.size() && parse_class(words[i], decl.storage)) ++i;
    if (i < words.size() && words[i] == "reference") {
        decl.reference = true;
        ++i;
    }
    if (i < words.size() && parse_type(words[i], decl.type)) {
        has_type = true;
        ++i;
    }
    if (decl.reference) {
        decl.referenced = decl.type;
        decl.type = ValueType::string;
    }
    if (!has_type) {
        error = i < words.size() ? fmt::format("unknown type '{}'", words[i]) : "missing type";
        return false;
    }
    if (i < words.size() && words[i] == "[") {
        int n = 0;
        const std::string_view count = i + 1 < words.size() ? words[i + 1] : std::string_view();
        const auto [end, ec] = std::from_chars(count.data(), count.data() + count.size(), n);
        if (ec != std::errc() || end != count.data() + count.size() || n < 1 ||
            i + 2 >= words.size() || words[i + 2] != "]") {
            error = "bad array size (expected '[n]' with n >= 1)";
            return false;
        }
        decl.array_size = n;
        i += 3;
    }
    if (require_name) {
        if (i >= words.size()) {
            error = "missing parameter name";
            return false;
        }
        decl.name = std::string(words[i]);
        ++i;
    }
    if (i < words.size()) {
        error = fmt::format("unexpected '{}'", words[i]);
        return false;
    }
    out = std::move(decl);
    return true;
}

DeclarationTable::DeclarationTable() {
    struct Entry {
        const char* name;
        StorageClass storage;
        ValueType type;
        int array_size;
    };
    using S = StorageClass;
    using T = ValueType;
    static const Entry k_predeclared[] = {
        // Geometry (RISpec table 3.4 / 5.x).
        {"P", S::vertex, T::point, 1},
        {"Pw", S::vertex, T::hpoint, 1},
        {"Pz", S::vertex, T::float_, 1},
        {"N", S::varying, T::normal, 1},
        {"Np", S::uniform, T::normal, 1},
        {"Cs", S::varying, T::color, 1},
        {"Os", S::varying, T::color, 1},
        {"s", S::varying, T::float_, 1},
        {"t", S::varying, T::float_, 1},
        {"st", S::varying, T::float_, 2},
        {"width", S::varying, T::float_, 1},
        {"constantwidth", S::constant, T::float_, 1},
        // Standard light sources.
        {"intensity", S::uniform, T::float_, 1},
        {"lightcolor", S::uniform, T::color, 1},
        {"from", S::uniform, T::point, 1},
        {"to", S::uniform, T::point, 1},
        {"coneangle", S::uniform, T::float_, 1},
        {"conedeltaangle", S::uniform, T::float_, 1},
        {"beamdistribution", S::uniform, T::float_, 1},
        // Standard surfaces, displacements and volumes.
        {"Ka", S::uniform, T::float_, 1},
        {"Kd", S::uniform, T::float_, 1},
        {"Ks", S::uniform, T::float_, 1},
        {"Kr", S::uniform, T::float_, 1},
        {"roughness", S::uniform, T::float_, 1},
        {"specularcolor", S::uniform, T::color, 1},
        {"texturename", S::uniform, T::string, 1},
        {"amplitude", S::uniform, T::float_, 1},
        {"mindistance", S::uniform, T::float_, 1},
        {"maxdistance", S::uniform, T::float_, 1},
        {"background", S::uniform, T::color, 1},
        {"distance", S::uniform, T::float_, 1},
        // Projection and options.
        {"fov", S::uniform, T::float_, 1},
    };
    for (const Entry& e : k_predeclared) {
        Declaration d;
        d.name = e.name;
        d.storage = e.storage;
        d.type = e.type;
        d.array_size = e.array_size;
        m_table.emplace(d.name, d);
    }
}

const Declaration* DeclarationTable::find(std::string_view name) const {
    const auto it = m_table.find(name);
    return it == m_table.end() ? nullptr : &it->second;
}

void DeclarationTable::declare(const Declaration& decl) {
    m_table[decl.name] = decl;
}

}  // namespace tress::rib
