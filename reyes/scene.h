// The frozen scene: camera, render options, primitives, lights and outputs, as the RIB loader
// left them. After freeze() nothing changes; buckets share it by const reference.
#pragma once

#include "lights/light_list.h"
#include "shading/occlusion.h"
#include "reyes/camera.h"
#include "reyes/filter.h"
#include "reyes/primitive.h"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace tress {

/// Display "name" "type" "mode": one output image (the first is the primary, "+name" adds more).
struct DisplayDesc {
    std::string name;
    std::string type;   ///< file, tiff, openexr, png...
    std::string mode;   ///< rgb, rgba, or AOV names separated by commas
    SourceLoc loc;
};

struct RenderOptions {
    int pixel_samples_x = 2, pixel_samples_y = 2;  ///< PixelSamples
    PixelFilter filter;                            ///< PixelFilter (RISpec default gaussian 2 2)
    float exposure_gain = 1.0f, exposure_gamma = 1.0f;
    int bucket_width = 16, bucket_height = 16;     ///< Option "limits" "bucketsize"
    int grid_size = 256;                           ///< Option "limits" "gridsize"
    int max_eye_splits = 10;                       ///< Option "limits" "eyesplits"
    uint64_t seed = 0;                             ///< Option "tress" "int seed" / --seed
    /// Seed of the hider's pixel-sample positions (Option "tress" "int pixelseed" /
    /// --pixel-seed); unset: `seed`, which otherwise drives only the lighting samples then.
    std::optional<uint64_t> pixel_seed;
    std::string strategy = "mis";                  ///< Option "tress" "string strategy"
    int light_samples_override = 0;                ///< --light-samples (0: the attributes')
    std::vector<std::string> aovs;                 ///< AOV names requested (--aov, DisplayChannel)
    /// The occlusion scene's build options: Option "tress" "string occlusioncurves"
    /// ["linear"|"bezier"], "float occlusionchordtolerance" (> 0, a fraction of the fibre
    /// radius), "int occlusionmaxchords" [1..64], "float occlusionchordmemory" (MB, >= 0),
    /// "int occlusionbezierrate" [0..16], "string occlusionquality" ["low"|"medium"|"high"]
    /// (docs/occlusion.md). render() passes them to OcclusionScene::build.
    OcclusionBuildOptions occlusion;
    /// Shadow-ray Russian roulette: Option "tress" "float shadowroulette" [f], f >= 0 times the
    /// vertex's mean unshadowed sample luminance is the threshold (shading/shadow_roulette.h);
    /// 0: off. render() passes it to IntegratorSettings::shadow_roulette. The default 1
    /// measured the lowest error at equal cost with the stratified selection (scenes/accuracy,
    /// docs/occlusion.md "Stratified roulette").
    float shadow_roulette = k_default_shadow_roulette;
    static constexpr float k_default_shadow_roulette = 1.0f;
};

struct Scene {
    CameraDesc camera_desc;
    std::unique_ptr<Camera> camera;
    RenderOptions options;
    std::vector<std::unique_ptr<Primitive>> primitives;
    /// Lights as the builder declares them; moved into `lights` by freeze().
    std::vector<std::unique_ptr<Light>> declared_lights;
    LightList lights;
    std::vector<DisplayDesc> displays;
    std::string source;  ///< the scene file

    /// Builds the camera from camera_desc and the light list; call once the options are final.
    void freeze() {
        camera = std::make_unique<Camera>(camera_desc);
        lights = LightList(std::move(declared_lights));
        declared_lights.clear();
    }
};

}  // namespace tress
