// Primitive variables as the pipeline holds them after the RIB layer: a name, a storage class,
// components per element and the values, already transformed to render (camera) space where
// their type asks for it (points, vectors, normals). Primitives interpolate them when they dice.
#pragma once

#include "reyes/util/math.h"

#include <string>
#include <string_view>
#include <vector>

namespace tress {

enum class Interp { constant, uniform, varying, vertex, facevarying };

struct PrimvarData {
    std::string name;
    Interp interp = Interp::constant;
    int components = 1;         ///< floats per element (3 for P, Cs, N)
    std::vector<float> values;  ///< element-major

    size_t element_count() const { return components ? values.size() / components : 0; }
    Vec3f vec3(size_t i) const { return {values[3 * i], values[3 * i + 1], values[3 * i + 2]}; }
};

using PrimvarList = std::vector<PrimvarData>;

inline const PrimvarData* find_primvar(const PrimvarList& list, std::string_view name) {
    for (const PrimvarData& p : list)
        if (p.name == name) return &p;
    return nullptr;
}

}  // namespace tress
