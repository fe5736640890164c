#include "reyes/subdiv.h"

#include "reyes/surface.h"
#include "reyes/util/hash.h"
#include "reyes/util/log.h"

#include <fmt/format.h>
#include <opensubdiv/bfr/refinerSurfaceFactory.h>
#include <opensubdiv/bfr/surface.h>
#include <opensubdiv/far/error.h>
#include <opensubdiv/far/topologyDescriptor.h>

#include <mutex>
#include <numeric>

namespace tress {

namespace {

namespace Bfr = OpenSubdiv::Bfr;
namespace Far = OpenSubdiv::Far;
namespace Sdc = OpenSubdiv::Sdc;
using BfrSurface = Bfr::Surface<float>;

enum Selector { k_vertex = 0, k_varying = 1, k_facevarying = 2 };

// OpenSubdiv reports topology problems through global callbacks that print to stdout by default;
// route them to our logger once (library code never writes to stdout).
void install_osd_callbacks() {
    static std::once_flag once;
    std::call_once(once, [] {
        Far::SetErrorCallback([](Far::ErrorType, const char* message) {
            log::debug("OpenSubdiv: {}", message);
        });
        Far::SetWarningCallback([](const char* message) { log::debug("OpenSubdiv: {}", message); });
    });
}

// The Bfr surfaces of one face, shared by all pieces of it.
struct FaceData {
    BfrSurface vertex, varying, facevarying;
    std::vector<float> P;  // vertex patch points, 3 floats each
    Bounds3f hull;         // box of the vertex patch points
};

class SubdivFace final : public ParametricSurface {
public:
    SubdivFace(std::shared_ptr<const Attributes> attributes, uint64_t id,
               std::shared_ptr<const FaceData> face, int subface, Bounds2f uv_range)
        : ParametricSurface(std::move(attributes), id, uv_range),
          m_face(std::move(face)),
          m_subface(subface) {
        // The normalised sub-face map is affine: keep its origin and Jacobian.
        const float o[2] = {0, 0}, x[2] = {1, 0}, y[2] = {0, 1};
        float uo[2] = {0, 0}, ux[2] = {1, 0}, uy[2] = {0, 1};
        if (m_subface >= 0) {
            const Bfr::Parameterization param = m_face->vertex.GetParameterization();
            param.ConvertNormalizedSubFaceToCoord(m_subface, o, uo);
            param.ConvertNormalizedSubFaceToCoord(m_subface, x, ux);
            param.ConvertNormalizedSubFaceToCoord(m_subface, y, uy);
        }
        m_origin = Vec2f(uo[0], uo[1]);
        m_du = Vec2f(ux[0], ux[1]) - m_origin;
        m_dv = Vec2f(uy[0], uy[1]) - m_origin;
    }

    SurfacePoint eval(float u, float v) const override {
        const Vec2f st = face_coord(u, v);
        const float uv[2] = {st.x, st.y};
        float P[3], Du[3], Dv[3];
        m_face->vertex.Evaluate(uv, m_face->P.data(), BfrSurface::PointDescriptor(3), P, Du, Dv);
        SurfacePoint sp;
        sp.P = Vec3f(P[0], P[1], P[2]);
        const Vec3f du(Du[0], Du[1], Du[2]), dv(Dv[0], Dv[1], Dv[2]);
        sp.dPdu = du * m_du.x + dv * m_du.y;
        sp.dPdv = du * m_dv.x + dv * m_dv.y;
        return sp;
    }

    void eval_custom_variable(const SurfaceVariable& var, float u, float v,
                              float* out) const override {
        const Vec2f st = face_coord(u, v);
        const float uv[2] = {st.x, st.y};
        const BfrSurface& s = var.selector == k_vertex    ? m_face->vertex
                              : var.selector == k_varying ? m_face->varying
                                                          : m_face->facevarying;
        s.Evaluate(uv, var.values.data(), BfrSurface::PointDescriptor(var.components), out);
    }

    std::unique_ptr<ParametricSurface> with_range(const Bounds2f& uv, uint64_t id) const override {
        auto f = std::make_unique<SubdivFace>(shared_attributes(), id, m_face, m_subface, uv);
        copy_base_to(*f);
        return f;
    }

    Bounds3f bound() const override {
        const Bounds2f& r = range();
        if (r.min == Vec2f(0.0f) && r.max == Vec2f(1.0f)) return pad_for_rounding(m_face->hull);
        constexpr int n = 9;
        Vec3f p[n][n];
        Bounds3f b;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                p[j][i] = eval(glm::mix(r.min.x, r.max.x, i / float(n - 1)),
                               glm::mix(r.min.y, r.max.y, j / float(n - 1)))
                              .P;
                b.extend(p[j][i]);
            }
        // Second differences measure how far the surface bends between samples.
        Vec3f pad(0.0f);
        for (int j = 0; j < n; ++j)
            for (int i = 1; i + 1 < n; ++i) {
                pad = glm::max(pad, glm::abs(p[j][i - 1] - 2.0f * p[j][i] + p[j][i + 1]));
                pad = glm::max(pad, glm::abs(p[i - 1][j] - 2.0f * p[i][j] + p[i + 1][j]));
            }
        for (int j = 0; j + 1 < n; ++j)
            for (int i = 0; i + 1 < n; ++i)
                pad = glm::max(pad,
                               glm::abs(p[j][i] - p[j][i + 1] - p[j + 1][i] + p[j + 1][i + 1]));
        b.min -= pad;
        b.max += pad;
        b.min = glm::max(b.min, m_face->hull.min);
        b.max = glm::min(b.max, m_face->hull.max);
        return pad_for_rounding(b);
    }

private:
    Vec2f face_coord(float u, float v) const { return m_origin + u * m_du + v * m_dv; }

    std::shared_ptr<const FaceData> m_face;
    int m_subface;  // -1 for a quad
    Vec2f m_origin{0.0f}, m_du{1.0f, 0.0f}, m_dv{0.0f, 1.0f};
};

void append(std::string* s, const std::string& m) {
    if (!s) return;
    if (!s->empty()) *s += "; ";
    *s += m;
}

}  // namespace

bool parse_subdiv_tags(const std::vector<std::string>& tags, const std::vector<int>& nargs,
                       const std::vector<int>& intargs, const std::vector<float>& floatargs,
                       SubdivTags& out, std::string* error, std::vector<std::string>* warnings) {
    out = SubdivTags();
    const size_t ntags = tags.size();
    size_t per_tag = 0;
    if (nargs.size() == 2 * ntags)
        per_tag = 2;
    else if (nargs.size() == 3 * ntags)
        per_tag = 3;
    if (ntags == 0 && nargs.empty()) per_tag = 2;
    if (per_tag == 0) {
        if (error)
            *error = fmt::format("SubdivisionMesh: {} tags need {} or {} nargs, got {}", ntags,
                                 2 * ntags, 3 * ntags, nargs.size());
        return false;
    }
    size_t ii = 0, fi = 0;
    for (size_t t = 0; t < ntags; ++t) {
        const int ni = nargs[t * per_tag], nf = nargs[t * per_tag + 1];
        if (ni < 0 || nf < 0 || ii + ni > intargs.size() || fi + nf > floatargs.size()) {
            if (error)
                *error = fmt::format("SubdivisionMesh: tag \"{}\" asks for {} ints and {} floats "
                                     "beyond the {} ints and {} floats given",
                                     tags[t], ni, nf, intargs.size(), floatargs.size());
            return false;
        }
        const int* iv = intargs.data() + ii;
        const float* fv = floatargs.data() + fi;
        const std::string& tag = tags[t];
        if (tag == "interpolateboundary") {
            const int mode = ni > 0 ? iv[0] : 1;
            out.boundary = mode == 0   ? SubdivTags::Boundary::none
                           : mode == 2 ? SubdivTags::Boundary::edge_only
                                       : SubdivTags::Boundary::edge_and_corner;
        } else if (tag == "crease") {
            if (ni >= 2 && nf >= 1) out.creases.push_back({std::vector<int>(iv, iv + ni), fv[0]});
        } else if (tag == "corner") {
            for (int k = 0; k < ni && nf > 0; ++k) {
                out.corners.push_back(iv[k]);
                out.corner_sharpness.push_back(fv[nf == ni ? k : 0]);
            }
        } else if (tag == "hole") {
            out.holes.insert(out.holes.end(), iv, iv + ni);
        } else if (warnings) {
            warnings->push_back(fmt::format("SubdivisionMesh: tag \"{}\" is not supported; "
                                            "ignored",
                                            tag));
        }
        ii += ni;
        fi += nf;
    }
    return true;
}

void make_subdivision_mesh(std::shared_ptr<const Attributes> attributes, uint64_t id,
                           const std::vector<int>& nverts, const std::vector<int>& indices,
                           const SubdivTags& tags, const PrimvarList& primvars,
                           std::vector<std::unique_ptr<Primitive>>& out, std::string* error) {
    if (error) error->clear();
    auto fail = [&](const std::string& m) {
        if (error) *error = "SubdivisionMesh: " + m;
    };
    const PrimvarData* P = find_primvar(primvars, "P");
    if (!P || P->components != 3) return fail("needs a vertex point P");
    const int npoints = static_cast<int>(P->element_count());
    const int nfaces = static_cast<int>(nverts.size());
    size_t total = 0;
    for (int n : nverts) {
        if (n < 3) return fail(fmt::format("a face has {} vertices (at least 3 needed)", n));
        total += n;
    }
    if (total != indices.size())
        return fail(fmt::format("{} face vertices declared but {} indices given", total,
                                indices.size()));
    for (int i : indices)
        if (i < 0 || i >= npoints)
            return fail(fmt::format("vertex index {} out of range [0, {})", i, npoints));
    // Crease chains become edge pairs; vertex and face indices are checked here so OpenSubdiv
    // never sees an out-of-range tag.
    std::vector<int> crease_pairs;
    std::vector<float> crease_weights;
    for (const SubdivTags::Crease& c : tags.creases)
        for (size_t k = 0; k + 1 < c.chain.size(); ++k) {
            const int a = c.chain[k], b = c.chain[k + 1];
            if (a < 0 || a >= npoints || b < 0 || b >= npoints)
                return fail(fmt::format("crease vertex out of range [0, {})", npoints));
            crease_pairs.push_back(a);
            crease_pairs.push_back(b);
            crease_weights.push_back(c.sharpness);
        }
    if (tags.corners.size() != tags.corner_sharpness.size())
        return fail("corner vertices and sharpness counts differ");
    for (int c : tags.corners)
        if (c < 0 || c >= npoints)
            return fail(fmt::format("corner vertex {} out of range [0, {})", c, npoints));
    std::vector<int> holes;
    for (int h : tags.holes)
        if (h >= 0 && h < nfaces) holes.push_back(h);

    // Which variables need Bfr evaluation, and whether a face-varying channel is needed.
    bool has_facevarying = false;
    for (const PrimvarData& pv : primvars)
        has_facevarying = has_facevarying || (pv.interp == Interp::facevarying && pv.name != "P");
    std::vector<int> fvar_indices;
    Far::TopologyDescriptor::FVarChannel channel;
    if (has_facevarying) {
        fvar_indices.resize(total);
        std::iota(fvar_indices.begin(), fvar_indices.end(), 0);
        channel.numValues = static_cast<int>(total);
        channel.valueIndices = fvar_indices.data();
    }

    install_osd_callbacks();
    Far::TopologyDescriptor desc;
    desc.numVertices = npoints;
    desc.numFaces = nfaces;
    desc.numVertsPerFace = nverts.data();
    desc.vertIndicesPerFace = indices.data();
    desc.numCreases = static_cast<int>(crease_weights.size());
    desc.creaseVertexIndexPairs = crease_pairs.data();
    desc.creaseWeights = crease_weights.data();
    desc.numCorners = static_cast<int>(tags.corners.size());
    desc.cornerVertexIndices = tags.corners.data();
    desc.cornerWeights = tags.corner_sharpness.data();
    desc.numHoles = static_cast<int>(holes.size());
    desc.holeIndices = holes.data();
    desc.numFVarChannels = has_facevarying ? 1 : 0;
    desc.fvarChannels = has_facevarying ? &channel : nullptr;

    Sdc::Options sdc;
    sdc.SetVtxBoundaryInterpolation(
        tags.boundary == SubdivTags::Boundary::none        ? Sdc::Options::VTX_BOUNDARY_NONE
        : tags.boundary == SubdivTags::Boundary::edge_only ? Sdc::Options::VTX_BOUNDARY_EDGE_ONLY
                                                           : Sdc::Options::VTX_BOUNDARY_EDGE_AND_CORNER);
    sdc.SetFVarLinearInterpolation(Sdc::Options::FVAR_LINEAR_ALL);
    using Factory = Far::TopologyRefinerFactory<Far::TopologyDescriptor>;
    std::unique_ptr<Far::TopologyRefiner> refiner(
        Factory::Create(desc, Factory::Options(Sdc::SCHEME_CATMARK, sdc)));
    if (!refiner) return fail("OpenSubdiv rejected the topology");
    Bfr::RefinerSurfaceFactory<> factory(*refiner);

    std::string warnings;
    std::vector<int> cv;
    for (int f = 0; f < nfaces; ++f) {
        if (!factory.FaceHasLimitSurface(f)) continue;
        auto face = std::make_shared<FaceData>();
        if (!factory.InitVertexSurface(f, &face->vertex)) continue;
        cv.resize(face->vertex.GetNumControlPoints());
        face->vertex.GetControlPointIndices(cv.data());
        bool finite = true;
        for (int i : cv) finite = finite && is_finite(P->vec3(i));
        if (!finite) {
            append(&warnings, fmt::format("face {} touches non-finite points; skipped", f));
            continue;
        }
        face->P.resize(size_t(face->vertex.GetNumPatchPoints()) * 3);
        face->vertex.PreparePatchPoints(P->values.data(), BfrSurface::PointDescriptor(3),
                                        face->P.data(), BfrSurface::PointDescriptor(3));
        for (size_t i = 0; i + 2 < face->P.size(); i += 3)
            face->hull.extend(Vec3f(face->P[i], face->P[i + 1], face->P[i + 2]));
        if (!is_finite(face->hull.min) || !is_finite(face->hull.max)) {
            append(&warnings, fmt::format("face {} has a non-finite limit surface; skipped", f));
            continue;
        }
        factory.InitVaryingSurface(f, &face->varying);
        if (has_facevarying) factory.InitFaceVaryingSurface(f, &face->facevarying, 0);

        // Variables: constant and uniform directly; the others as Bfr patch points.
        VariableLayout layout;
        layout.uniform = f;
        layout.vertex.clear();  // vertex, varying, facevarying are handled below
        PrimvarList simple;
        for (const PrimvarData& pv : primvars)
            // The limit surface's normal is exact: a user N does not replace it.
            if ((pv.interp == Interp::constant || pv.interp == Interp::uniform) && pv.name != "N")
                simple.push_back(pv);
        std::string var_error;
        SurfaceVariables vars = make_surface_variables(simple, layout, &var_error);
        for (const PrimvarData& pv : primvars) {
            if (pv.name == "P" || pv.name == "N" || pv.name == "Pw" || pv.components <= 0 ||
                pv.interp == Interp::constant || pv.interp == Interp::uniform)
                continue;
            const int sel = pv.interp == Interp::facevarying ? k_facevarying
                            : pv.interp == Interp::varying   ? k_varying
                                                             : k_vertex;
            const BfrSurface& s = sel == k_vertex    ? face->vertex
                                  : sel == k_varying ? face->varying
                                                     : face->facevarying;
            const size_t need = sel == k_facevarying ? total : size_t(npoints);
            if (!s.IsValid() || pv.element_count() < need) {
                append(&var_error, fmt::format("primitive variable \"{}\" has {} values, too few "
                                               "for this mesh; ignored",
                                               pv.name, pv.values.size()));
                continue;
            }
            SurfaceVariable var;
            var.name = pv.name;
            var.components = pv.components;
            var.mode = SurfaceVariable::Mode::custom;
            var.selector = sel;
            var.values.resize(size_t(s.GetNumPatchPoints()) * pv.components);
            s.PreparePatchPoints(pv.values.data(), BfrSurface::PointDescriptor(pv.components),
                                 var.values.data(), BfrSurface::PointDescriptor(pv.components));
            vars.push_back(std::move(var));
        }
        if (!var_error.empty() && warnings.find(var_error) == std::string::npos)
            append(&warnings, var_error);
        auto shared_vars = std::make_shared<const SurfaceVariables>(std::move(vars));

        const Bfr::Parameterization param = face->vertex.GetParameterization();
        const int nsub = param.HasSubFaces() ? param.GetFaceSize() : 1;
        for (int s = 0; s < nsub; ++s) {
            auto prim = std::make_unique<SubdivFace>(
                attributes, hash_combine({id, static_cast<uint64_t>(f), static_cast<uint64_t>(s)}),
                face, param.HasSubFaces() ? s : -1, Bounds2f(Vec2f(0.0f), Vec2f(1.0f)));
            prim->set_variables(shared_vars);
            out.push_back(std::move(prim));
        }
    }
    if (error) *error = warnings.empty() ? std::string() : "SubdivisionMesh: " + warnings;
}

}  // namespace tress
