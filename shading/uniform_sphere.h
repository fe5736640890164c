// The baseline strategy for hair: directions uniform on the sphere (pdf 1 / (4 pi)), behind the
// same calls as SadeghiHair (eval / pdf / sample), so the integrator and the tests can swap it for
// ISHair and compare. The caller passes stratified or QMC numbers u. Conventions: shading/bsdf.h.
// Thread-safety: immutable; holds a reference to the model, which must outlive it.
#pragma once

#include "shading/hair_sadeghi.h"

#include <optional>
#include <string_view>

namespace tress {

/// Which sampling strategy draws hair directions.
enum class HairStrategy { ishair, uniform };

/// "ishair" or "uniform"; nothing for any other name.
std::optional<HairStrategy> parse_hair_strategy(std::string_view name);

class UniformSphereHair {
public:
    explicit UniformSphereHair(const SadeghiHair& model) : m_model(model) {}

    /// The model's f, lobes and cosine at wi, with pdf = 1 / (4 pi).
    SadeghiHair::Eval eval(const Vec3f& wi) const;
    /// 1 / (4 pi) per steradian, for every direction.
    float pdf(const Vec3f& wi) const;
    /// wi uniform on the sphere (u.x -> cos theta about the tangent, u.y -> azimuth); f re-evaluated.
    BsdfSample sample(Vec2f u) const;

private:
    const SadeghiHair& m_model;
};

}  // namespace tress
