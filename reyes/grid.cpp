#include "reyes/grid.h"

namespace tress {

void Grid::allocate(int nu_, int nv_, GridKind kind_) {
    kind = kind_;
    nu = nu_;
    nv = nv_;
    const size_t n = static_cast<size_t>(nu) * nv;
    P.resize(n);
    N.resize(n);
    u.resize(n);
    v.resize(n);
    Cs.resize(n);
    Os.resize(n);
    id.resize(n);
    if (kind == GridKind::hair) {
        T.resize(n);
        width.resize(n);
    } else {
        T.clear();
        width.clear();
    }
}

Bounds3f Grid::bound() const {
    Bounds3f b;
    for (const Vec3f& p : P) b.extend(p);
    return b;
}

const GridPrimvar* Grid::find_primvar(const std::string& name) const {
    for (const GridPrimvar& pv : primvars)
        if (pv.name == name) return &pv;
    return nullptr;
}

}  // namespace tress
