// The light interface's default batch sampling (lights/light.h): one sample() per number, for
// lights whose sampling touches little memory (area lights); the environment light overrides it.
#include "lights/light.h"

#include "reyes/util/check.h"

namespace tress {

int Light::sample_n(const LightPoint& lp, std::span<const Vec2f> u, LightTable table,
                    std::span<LightSample> out) const {
    TRESS_CHECK(u.size() == out.size());
    int drawn = 0;
    for (size_t i = 0; i < u.size(); ++i) {
        LightSample s;
        if (sample(lp, u[i], table, s)) {
            out[i] = s;
            ++drawn;
        } else {
            out[i] = LightSample{};
        }
    }
    return drawn;
}

}  // namespace tress
