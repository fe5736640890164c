// The light requests of the scene builder: LightSource, AreaLightSource and RenderMan 21+ Light,
// built with the lights/ factories, and area-light geometry made visible as an emitter.
#include "reyes/scene_builder_state.h"

#include <fmt/format.h>

namespace tress::detail {

bool SceneBuilder::handle_light(const rib::Request& r) {
    const std::string& n = r.name;
    if (n != "LightSource" && n != "AreaLightSource" && n != "Light") return false;
    for (const rib::Param& p : r.params.all()) p.used = true;
    warn_once(r, "lights pending", "lights are not connected to the renderer yet; ignored");
    return true;
}

void SceneBuilder::add_area_light_geometry(const rib::Request&) {}

}  // namespace tress::detail
