// Typed look-ups in a RIB parameter list.
#include "reyes/rib/params.h"

#include <cmath>
#include <limits>

namespace tress::rib {

const Param* ParamList::find(std::string_view name) const {
    for (const Param& p : m_params) {
        if (p.decl.name == name) {
            p.used = true;
            return &p;
        }
    }
    return nullptr;
}

std::optional<float> ParamList::get_float(std::string_view name) const {
    const Param* p = find(name);
    if (!p || p->floats.empty()) return std::nullopt;
    return p->floats[0];
}

std::optional<int> ParamList::get_int(std::string_view name) const {
    const Param* p = find(name);
    if (!p) return std::nullopt;
    if (!p->ints.empty()) return p->ints[0];
    if (p->floats.empty()) return std::nullopt;
    const float f = p->floats[0];
    if (std::trunc(f) != f || std::fabs(f) > static_cast<float>(std::numeric_limits<int>::max()))
        return std::nullopt;
    return static_cast<int>(f);
}

std::optional<std::string> ParamList::get_string(std::string_view name) const {
    const Param* p = find(name);
    if (!p || p->strings.empty()) return std::nullopt;
    return p->strings[0];
}

std::optional<Color3f> ParamList::get_color(std::string_view name) const {
    const Param* p = find(name);
    if (!p) return std::nullopt;
    if (p->floats.size() == 1) return Color3f(p->floats[0]);
    if (p->floats.size() < 3) return std::nullopt;
    return Color3f(p->floats[0], p->floats[1], p->floats[2]);
}

std::optional<Vec3f> ParamList::get_point(std::string_view name) const {
    const Param* p = find(name);
    if (!p || p->floats.size() < 3) return std::nullopt;
    return Vec3f(p->floats[0], p->floats[1], p->floats[2]);
}

std::vector<const Param*> ParamList::unused() const {
    std::vector<const Param*> out;
    for (const Param& p : m_params)
        if (!p.used) out.push_back(&p);
    return out;
}

Param& ParamList::add(Param param) {
    for (Param& p : m_params)
        if (p.decl.name == param.decl.name) return p = std::move(param);
    m_params.push_back(std::move(param));
    return m_params.back();
}

}  // namespace tress::rib
