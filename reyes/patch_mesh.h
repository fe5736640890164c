// PatchMesh (RISpec 3.2 §5.3, RiPatchMesh): a rectangular nu x nv array of control points
// (u fastest) that is a grid of bilinear or bicubic patches, each direction "periodic" (wrapping
// the last patch round to the first points) or "nonperiodic". A bicubic direction of n points
// with basis step s has (n - 4) / s + 1 patches nonperiodic and n / s periodic; patch i uses
// points i*s .. i*s+3 (mod n). A bilinear direction has n - 1 or n patches. Varying and
// facevarying values sit at the patch corners ((patches + 1) per direction nonperiodic, patches
// periodic), uniform values one per patch. The mesh is expanded into one Patch primitive per face
// (patches.h), each with its own 4 or 16 control points and its share of every variable: the
// pieces are what the split stage would make first anyway, and each is then diced, bounded and
// occluded exactly like the equivalent Patch request.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "reyes/basis.h"
#include "reyes/primitive.h"
#include "reyes/primvars.h"
#include "reyes/surface.h"

namespace tress {

/// The request's shape: patch type, control-point counts, wrap modes and the current bases
/// (their steps are the basis steps of RiBasis; bilinear meshes ignore them).
struct PatchMeshDesc {
    bool bicubic = false;
    int nu = 0, nv = 0;
    bool uperiodic = false, vperiodic = false;
    CubicBasis ubasis, vbasis;
};

/// Patches along one direction of n control points, or nullopt when n does not fit the type,
/// wrap and step (nonperiodic bicubic: n = 4 + k*step; periodic: a multiple of step).
std::optional<int> patch_mesh_faces(bool bicubic, int n, int step, bool periodic);

/// The elements patch (i, j) reads (i along u, j along v): its 4 or 16 vertex indices (u fastest),
/// its uniform index j*nupatches + i and its 4 corner indices into the varying grid.
/// Precondition: the desc fits (patch_mesh_faces) and i, j are in range.
VariableLayout patch_mesh_layout(const PatchMeshDesc& d, int i, int j);

/// Appends one Patch primitive per face, row by row (u fastest), each with the id next_id()
/// returns for it. `primvars` holds vertex P in render space (nu * nv points) and the other
/// variables with the counts above. Returns false, adds nothing and sets *error when the shape
/// does not fit or P has the wrong count; a variable too short for the mesh is skipped and named in
/// *error (the mesh is still added).
bool make_patch_mesh(std::shared_ptr<const Attributes> attributes, const PatchMeshDesc& d,
                     const PrimvarList& primvars, const std::function<uint64_t()>& next_id,
                     std::vector<std::unique_ptr<Primitive>>& out, std::string* error);

}  // namespace tress
