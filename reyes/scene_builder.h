// The RIB scene builder: a rib::RequestHandler that keeps the RISpec graphics state (option and
// attribute state, the attribute and transform stacks, named coordinate systems, the light list,
// Orientation and Sides, the current bases, area-light geometry) and turns requests into the
// frozen Scene. Render space is camera space. Diagnostics carry the request's location; the
// builder reports every error it can and leaves the decision to stop to its caller.
// Thread-safety: single-threaded (it runs inside the reader).
#pragma once

#include "reyes/rib/request.h"
#include "reyes/scene.h"
#include "reyes/util/diagnostics.h"

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tress {

namespace rib {
class Reader;
}

/// What the command line overrides in the scene (applied after the RIB is read).
struct SceneOverrides {
    int xres = 0, yres = 0;               ///< --res
    bool crop_set = false;
    float crop[4] = {0, 1, 0, 1};         ///< --crop
    int pixel_samples = 0;                ///< --pixel-samples N: N x N
    float shading_rate = 0.0f;            ///< --shading-rate
    bool seed_set = false;
    uint64_t seed = 0;                    ///< --seed
    std::optional<uint64_t> pixel_seed;   ///< --pixel-seed
    std::string strategy;                 ///< --strategy
    int light_samples = 0;                ///< --light-samples
    std::vector<std::string> aovs;        ///< --aov
};

/// Reads `path` into `scene`. Returns false when the file cannot be read or has errors (all of
/// them reported through `diagnostics`).
bool load_scene(const std::string& path, const SceneOverrides& overrides, Diagnostics& diagnostics,
                Scene& scene);
/// The same for RIB text (tests).
bool load_scene_string(std::string_view text, const std::string& name,
                       const SceneOverrides& overrides, Diagnostics& diagnostics, Scene& scene);

}  // namespace tress
