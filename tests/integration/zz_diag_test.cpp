#include "integration_helpers.h"
#include "lights/light_factory.h"
#include "lights/light_list.h"
#include "shading/integrator.h"
#include "shading/hair_sadeghi.h"
#include "support/sphere_quadrature.h"
namespace tress::test {
TEST(Diag, MapHair) {
    EnvironmentLightDesc d;
    d.map_path = studio_map();
    auto built = make_environment_light(d);
    ASSERT_TRUE(built) << built.error;
    const EnvironmentLight* env = built.light.get();
    printf("map %d x %d\n", env->map_width(), env->map_height());
    std::vector<std::unique_ptr<Light>> ls;
    ls.push_back(std::move(built.light));
    LightList lights(std::move(ls));
    HairArtistParams a;
    LitMaterial m; m.kind = LitMaterial::Kind::hair; m.hair = resolve(a);
    Vec3f P(0), N(0, 0, 1), wo = glm::normalize(Vec3f(0.2f, 0.1f, 1)), T = glm::normalize(Vec3f(0, 1, 0.3f));
    float width = 0.01f;
    uint64_t id = 5;
    const SadeghiHair hair(m.hair, T, wo);
    const GaussLegendre& gl = gauss_legendre(8);
    double q = 0;
    const int panels = 256;
    for (int pt = 0; pt < panels; ++pt) for (size_t it = 0; it < 8; ++it) {
        double th = -M_PI/2 + M_PI * (pt + 0.5 + 0.5 * gl.nodes[it]) / panels, wt = gl.weights[it] * 0.5 * M_PI / panels;
        for (int pp = 0; pp < panels; ++pp) for (size_t ip = 0; ip < 8; ++ip) {
            double ph = -M_PI + 2 * M_PI * (pp + 0.5 + 0.5 * gl.nodes[ip]) / panels, wp = gl.weights[ip] * M_PI / panels;
            Vec3f wi = hair.direction(float(th), float(ph));
            auto e = hair.eval(wi);
            q += wt * wp * std::cos(th) * e.f[0] * e.cos_term * env->radiance(wi)[0];
        }
    }
    printf("quadrature %g\n", q);
    const std::vector<int> all = {0};
    for (Strategy st : {Strategy::mis, Strategy::light, Strategy::bsdf, Strategy::uniform}) {
        double sum = 0, sum2 = 0;
        const int K = 16;
        for (int k = 0; k < K; ++k) {
            IntegratorSettings is; is.strategy = st; is.seed = k;
            Integrator integ(lights, nullptr, is);
            ShadingBatch b; b.count = 1; b.P = &P; b.N = &N; b.T = &T; b.wo = &wo; b.width = &width; b.id = &id;
            b.lights = all; b.light_samples = b.bsdf_samples = 4096;
            Color3f Ci;
            integ.shade(m, b, AovLayout{}, &Ci, nullptr);
            sum += Ci[0]; sum2 += Ci[0] * Ci[0];
        }
        double mean = sum / K, se = std::sqrt((sum2 / K - mean * mean) / (K - 1));
        printf("%s %g +- %g\n", to_string(st), mean, se);
    }
}
}
