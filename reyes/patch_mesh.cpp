#include "reyes/patch_mesh.h"

#include <fmt/format.h>

#include <tuple>

#include "reyes/patches.h"

namespace tress {

std::optional<int> patch_mesh_faces(bool bicubic, int n, int step, bool periodic) {
    if (!bicubic) {
        if (n < 2) return std::nullopt;
        return periodic ? n : n - 1;
    }
    if (step < 1) return std::nullopt;
    if (!periodic) {
        if (n < 4 || (n - 4) % step != 0) return std::nullopt;
        return (n - 4) / step + 1;
    }
    if (n < step || n % step != 0) return std::nullopt;
    return n / step;
}

VariableLayout patch_mesh_layout(const PatchMeshDesc& d, int i, int j) {
    const int fu = *patch_mesh_faces(d.bicubic, d.nu, d.ubasis.step, d.uperiodic);
    const int fv = *patch_mesh_faces(d.bicubic, d.nv, d.vbasis.step, d.vperiodic);
    VariableLayout layout;
    layout.uniform = j * fu + i;
    // Corners of the varying grid; a periodic direction wraps its last corner to the first.
    const int cu = d.uperiodic ? fu : fu + 1, cv = d.vperiodic ? fv : fv + 1;
    const int i1 = (i + 1) % cu, j1 = (j + 1) % cv;
    layout.varying = {j * cu + i, j * cu + i1, j1 * cu + i, j1 * cu + i1};
    layout.facevarying = layout.varying;
    const int order = d.bicubic ? 4 : 2;
    const int su = d.bicubic ? d.ubasis.step : 1, sv = d.bicubic ? d.vbasis.step : 1;
    layout.vertex.resize(size_t(order) * order);
    for (int b = 0; b < order; ++b)
        for (int a = 0; a < order; ++a) {
            const int u = (i * su + a) % d.nu, v = (j * sv + b) % d.nv;
            layout.vertex[size_t(b) * order + a] = v * d.nu + u;
        }
    return layout;
}

bool make_patch_mesh(std::shared_ptr<const Attributes> attributes, const PatchMeshDesc& d,
                     const PrimvarList& primvars, const std::function<uint64_t()>& next_id,
                     std::vector<std::unique_ptr<Primitive>>& out, std::string* error) {
    auto fail = [&](std::string message) {
        if (error) *error = std::move(message);
        return false;
    };
    const char* type = d.bicubic ? "bicubic" : "bilinear";
    const std::optional<int> fu = patch_mesh_faces(d.bicubic, d.nu, d.ubasis.step, d.uperiodic);
    const std::optional<int> fv = patch_mesh_faces(d.bicubic, d.nv, d.vbasis.step, d.vperiodic);
    for (const auto& [faces, n, step, periodic, dir] :
         {std::tuple{fu, d.nu, d.ubasis.step, d.uperiodic, 'u'},
          std::tuple{fv, d.nv, d.vbasis.step, d.vperiodic, 'v'}})
        if (!faces)
            return fail(fmt::format("n{} = {} does not fit a {} {} patch mesh{}", dir, n,
                                    periodic ? "periodic" : "nonperiodic", type,
                                    d.bicubic ? fmt::format(" with {} step {}", dir, step) : ""));
    const PrimvarData* P = find_primvar(primvars, "P");
    const size_t npoints = size_t(d.nu) * size_t(d.nv);
    if (!P || P->components != 3 || P->element_count() != npoints)
        return fail(fmt::format("PatchMesh \"{}\" {} x {} needs {} vertex points P, got {}", type,
                                d.nu, d.nv, npoints,
                                P && P->components == 3 ? P->element_count() : 0));
    std::vector<std::unique_ptr<Primitive>> patches;
    patches.reserve(size_t(*fu) * size_t(*fv));
    std::string first_problem;
    for (int j = 0; j < *fv; ++j)
        for (int i = 0; i < *fu; ++i) {
            std::string patch_error;
            auto p = make_patch(attributes, next_id(), d.bicubic, d.ubasis, d.vbasis, primvars,
                                patch_mesh_layout(d, i, j), &patch_error);
            if (!p) return fail(fmt::format("patch ({}, {}): {}", i, j, patch_error));
            // Every patch skips the same short variables: name them once.
            if (first_problem.empty()) first_problem = patch_error;
            patches.push_back(std::move(p));
        }
    if (error) *error = first_problem;
    for (auto& p : patches) out.push_back(std::move(p));
    return true;
}

}  // namespace tress
