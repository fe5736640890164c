// The graphics state a primitive carries into the pipeline once the scene is frozen: its
// material, colour, opacity, shading rate, sides, visibility and sampling settings. Shared
// (immutable) between all primitives declared in the same attribute state.
#pragma once

#include "reyes/util/diagnostics.h"
#include "reyes/util/math.h"
#include "shading/hair_params.h"

#include <memory>
#include <string>
#include <vector>

namespace tress {

enum class SurfaceKind {
    constant,  ///< Surface "constant": Ci = Cs, no lighting
    matte,     ///< Surface "matte": Lambert with albedo Kd * Cs
    diffuse,   ///< Bxdf "PxrDiffuse": Lambert with diffuseColor
    hair,      ///< Surface "hair" / Bxdf "hair": Sadeghi et al. 2010
    emitter,   ///< geometry of an area light: shows its radiance to the camera
};

struct Material {
    SurfaceKind kind = SurfaceKind::constant;
    std::string name;             ///< shader name as written in the RIB
    Color3f diffuse_color{0.5f};  ///< matte: Kd (times Cs); PxrDiffuse: diffuseColor
    HairArtistParams hair;        ///< hair parameters before per-vertex overrides
    Color3f emission{0.0f};       ///< emitter radiance
    SourceLoc loc;                ///< where the material was declared
};

struct Attributes {
    std::shared_ptr<const Material> material;
    float shading_rate = 1.0f;     ///< area in pixels of a micropolygon
    bool two_sided = true;         ///< Sides 2
    bool reverse_orientation = false;
    bool camera_visible = true;    ///< Attribute "visibility" "int camera"
    bool casts_shadows = true;     ///< "visibility" "transmission" / "tress" "castshadows"
    int light_samples = 16;        ///< Attribute "tress" "int lightsamples" (per light)
    int bsdf_samples = 16;         ///< Attribute "tress" "int bsdfsamples"
    std::vector<int> lights;       ///< indices of the lights that illuminate this state
    std::string identifier;        ///< Attribute "identifier" "name"
    SourceLoc loc;                 ///< where the primitive was declared
};

}  // namespace tress
