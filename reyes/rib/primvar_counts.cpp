// Storage-class element counts per primitive and the parameter-count checker.
#include "reyes/rib/primvar_counts.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "reyes/rib/signatures.h"

namespace tress::rib {

namespace {

constexpr std::string_view k_quadrics[] = {"Sphere", "Cone",       "Cylinder",   "Disk",
                                           "Torus",  "Paraboloid", "Hyperboloid"};
constexpr std::string_view k_others[] = {"Polygon",         "GeneralPolygon",
                                         "PointsPolygons",  "PointsGeneralPolygons",
                                         "SubdivisionMesh", "HierarchicalSubdivisionMesh",
                                         "Patch",           "PatchMesh",
                                         "NuPatch",         "Points",
                                         "Curves",          "Blobby"};

bool is_quadric(std::string_view name) {
    return std::find(std::begin(k_quadrics), std::end(k_quadrics), name) != std::end(k_quadrics);
}

// Reads the request's checks and reports; `ok` turns false on the first problem.
class Counter {
  public:
    Counter(const Request& r, Diagnostics& d) : m_request(r), m_diagnostics(d) {}

    void fail(const SourceLoc& loc, std::string message) {
        m_diagnostics.error(loc, m_request.name, std::move(message));
        m_ok = false;
    }
    bool ok() const { return m_ok; }

    // The signature's name for a positional argument.
    std::string_view arg_name(size_t index) const {
        const Signature* sig = find_signature(m_request.name);
        return sig && index < sig->args.size() ? sig->args[index].name : "argument";
    }

    // A whole-number array argument, each value >= `min`.
    const std::vector<int>* ints(size_t index, int min) {
        const Arg& a = m_request.args[index];
        if (a.ints.size() != a.numbers.size()) {
            fail(a.loc, fmt::format("{} must hold whole numbers", arg_name(index)));
            return nullptr;
        }
        for (size_t i = 0; i < a.ints.size(); ++i) {
            if (a.ints[i] < min) {
                fail(a.loc, fmt::format("{} holds {} at position {}; the least allowed is {}",
                                        arg_name(index), a.ints[i], i, min));
                return nullptr;
            }
        }
        return &a.ints;
    }
    // A whole-number scalar argument >= min.
    std::optional<int> integer(size_t index, int min) {
        const Arg& a = m_request.args[index];
        const float f = a.number();
        if (!(f >= static_cast<float>(min) && f <= 1e9f) || std::trunc(f) != f) {
            fail(a.loc,
                 fmt::format("{} must be a whole number >= {}, found {}", arg_name(index), min, f));
            return std::nullopt;
        }
        return static_cast<int>(f);
    }
    // A string argument that must be one of two words; returns the index of the match.
    std::optional<int> choice(size_t index, std::string_view a, std::string_view b) {
        const Arg& arg = m_request.args[index];
        if (arg.string() == a) return 0;
        if (arg.string() == b) return 1;
        fail(arg.loc, fmt::format("expected \"{}\" or \"{}\", found \"{}\"", a, b, arg.string()));
        return std::nullopt;
    }
    // Element count of the position parameter (P, else Pw, else Pz where allowed).
    std::optional<size_t> positions(bool allow_pz) {
        for (const char* name : {"P", "Pw", "Pz"}) {
            if (!allow_pz && name[1] == 'z') continue;
            for (const Param& p : m_request.params.all())
                if (p.decl.name == name) return p.element_count();
        }
        fail(m_request.loc,
             allow_pz ? "missing \"P\" (or \"Pw\" or \"Pz\")" : "missing \"P\" (or \"Pw\")");
        return std::nullopt;
    }
    size_t sum(const std::vector<int>& v) { return std::accumulate(v.begin(), v.end(), size_t(0)); }

    // Indexed meshes: nvertices per face and the flat index list.
    std::optional<PrimvarCounts> mesh(size_t faces_arg, size_t verts_arg, int min_face) {
        const std::vector<int>* nverts = ints(faces_arg, min_face);
        const std::vector<int>* verts = ints(verts_arg, 0);
        if (!nverts || !verts) return std::nullopt;
        const size_t total = sum(*nverts);
        if (total != verts->size()) {
            fail(m_request.args[verts_arg].loc,
                 fmt::format("the faces use {} vertex indices but {} are given", total,
                             verts->size()));
            return std::nullopt;
        }
        const std::optional<size_t> given = positions(false);
        if (!given) return std::nullopt;
        const size_t max_index =
            verts->empty() ? 0 : size_t(*std::max_element(verts->begin(), verts->end()));
        PrimvarCounts c;
        c.uniform = nverts->size();
        // npoints is the largest index + 1; extra unreferenced points are allowed.
        c.varying = c.vertex = std::max(verts->empty() ? 0 : max_index + 1, *given);
        c.facevarying = c.facevertex = total;
        return c;
    }

  private:
    const Request& m_request;
    Diagnostics& m_diagnostics;
    bool m_ok = true;
};

std::optional<PrimvarCounts> curves(const Request& r, BasisSteps steps, Counter& c) {
    const std::optional<int> cubic = c.choice(0, "linear", "cubic");
    const std::optional<int> periodic = c.choice(2, "nonperiodic", "periodic");
    const std::vector<int>* nverts = c.ints(1, 1);
    if (!cubic || !periodic || !nverts) return std::nullopt;
    const int step = steps.vstep;
    if (*cubic && step < 1) {
        c.fail(r.loc, fmt::format("the v basis step is {}; cubic curves need a step >= 1", step));
        return std::nullopt;
    }
    PrimvarCounts out;
    out.uniform = nverts->size();
    out.varying = out.vertex = 0;
    for (size_t i = 0; i < nverts->size(); ++i) {
        const int n = (*nverts)[i];
        int segments = 0;
        std::string need;
        if (!*cubic) {
            segments = *periodic ? n : n - 1;
            if (n < 2) need = "at least 2";
        } else if (!*periodic) {
            segments = (n - 4) / step + 1;
            if (n < 4 || (n - 4) % step != 0) need = fmt::format("4 + {}k", step);
        } else {
            segments = n / step;
            if (n < 3 || n % step != 0) need = fmt::format("a multiple of {} (at least 3)", step);
        }
        if (!need.empty()) {
            c.fail(r.args[1].loc,
                   fmt::format("curve {} has {} vertices; a {} {} curve{} needs {}", i, n,
                               *periodic ? "periodic" : "nonperiodic", *cubic ? "cubic" : "linear",
                               *cubic ? fmt::format(" with v step {}", step) : "", need));
            continue;
        }
        out.vertex += static_cast<size_t>(n);
        out.varying += static_cast<size_t>(segments + (*periodic ? 0 : 1));
    }
    if (!c.ok()) return std::nullopt;
    out.facevarying = out.facevertex = out.varying;
    return out;
}

// Faces of a patch mesh in one direction, and whether that direction is periodic.
std::optional<int> patch_faces(const Request& r, Counter& c, bool cubic, int n, int step,
                               bool periodic, const char* dir) {
    int faces = 0;
    bool bad = false;
    if (!cubic) {
        faces = periodic ? n : n - 1;
        bad = n < 2;
    } else if (!periodic) {
        faces = (n - 4) / step + 1;
        bad = step < 1 || n < 4 || (n - 4) % step != 0;
    } else {
        faces = step >= 1 ? n / step : 0;
        bad = step < 1 || n < step || n % step != 0;
    }
    if (bad) {
        c.fail(r.loc,
               fmt::format("n{} = {} does not fit a {} {} patch mesh{}", dir, n,
                           periodic ? "periodic" : "nonperiodic", cubic ? "bicubic" : "bilinear",
                           cubic ? fmt::format(" with {} step {}", dir, step) : ""));
        return std::nullopt;
    }
    return faces;
}

std::optional<PrimvarCounts> patch_mesh(const Request& r, BasisSteps steps, Counter& c) {
    const std::optional<int> cubic = c.choice(0, "bilinear", "bicubic");
    const std::optional<int> nu = c.integer(1, 1);
    const std::optional<int> uper = c.choice(2, "nonperiodic", "periodic");
    const std::optional<int> nv = c.integer(3, 1);
    const std::optional<int> vper = c.choice(4, "nonperiodic", "periodic");
    if (!cubic || !nu || !uper || !nv || !vper) return std::nullopt;
    const std::optional<int> fu = patch_faces(r, c, *cubic, *nu, steps.ustep, *uper, "u");
    const std::optional<int> fv = patch_faces(r, c, *cubic, *nv, steps.vstep, *vper, "v");
    if (!fu || !fv) return std::nullopt;
    PrimvarCounts out;
    out.uniform = size_t(*fu) * size_t(*fv);
    out.varying = size_t(*fu + (*uper ? 0 : 1)) * size_t(*fv + (*vper ? 0 : 1));
    out.vertex = size_t(*nu) * size_t(*nv);
    out.facevarying = out.facevertex = out.varying;
    return out;
}

std::optional<PrimvarCounts> nu_patch(const Request& r, Counter& c) {
    const std::optional<int> nu = c.integer(0, 1);
    const std::optional<int> uorder = c.integer(1, 1);
    const std::optional<int> nv = c.integer(5, 1);
    const std::optional<int> vorder = c.integer(6, 1);
    if (!nu || !uorder || !nv || !vorder) return std::nullopt;
    if (*uorder > *nu) c.fail(r.args[1].loc, fmt::format("uorder {} exceeds nu {}", *uorder, *nu));
    if (*vorder > *nv) c.fail(r.args[6].loc, fmt::format("vorder {} exceeds nv {}", *vorder, *nv));
    if (r.args[2].numbers.size() != size_t(*nu + *uorder))
        c.fail(r.args[2].loc, fmt::format("uknot needs nu + uorder = {} values, given {}",
                                          *nu + *uorder, r.args[2].numbers.size()));
    if (r.args[7].numbers.size() != size_t(*nv + *vorder))
        c.fail(r.args[7].loc, fmt::format("vknot needs nv + vorder = {} values, given {}",
                                          *nv + *vorder, r.args[7].numbers.size()));
    if (!c.ok()) return std::nullopt;
    PrimvarCounts out;
    out.uniform = size_t(*nu - *uorder + 1) * size_t(*nv - *vorder + 1);
    out.varying = size_t(*nu - *uorder + 2) * size_t(*nv - *vorder + 2);
    out.vertex = size_t(*nu) * size_t(*nv);
    out.facevarying = out.facevertex = out.varying;
    return out;
}

std::optional<PrimvarCounts> subdivision(const Request& r, Counter& c) {
    std::optional<PrimvarCounts> out = c.mesh(1, 2, 3);
    if (r.args.size() == 3) return out;
    if (r.args.size() < 7) {
        c.fail(r.args[3].loc, "tags need the nargs, intargs and floatargs arrays after them");
        return std::nullopt;
    }
    // Tags: nargs holds 2 numbers per tag (int and float counts), or 3 (with string counts).
    const size_t ntags = r.args[3].strings.size();
    const std::vector<int>* nargs = c.ints(4, 0);
    if (!nargs) return std::nullopt;
    const bool hierarchical = r.name == "HierarchicalSubdivisionMesh";
    size_t stride = hierarchical ? 3 : 2;
    if (!hierarchical && ntags > 0 && nargs->size() == 3 * ntags) stride = 3;
    if (nargs->size() != stride * ntags) {
        c.fail(r.args[4].loc, fmt::format("{} tags need {} nargs values, given {}", ntags,
                                          stride * ntags, nargs->size()));
        return std::nullopt;
    }
    size_t nint = 0, nfloat = 0;
    for (size_t t = 0; t < ntags; ++t) {
        nint += size_t((*nargs)[stride * t]);
        nfloat += size_t((*nargs)[stride * t + 1]);
    }
    if (r.args[5].numbers.size() != nint)
        c.fail(r.args[5].loc, fmt::format("nargs call for {} integer arguments, given {}", nint,
                                          r.args[5].numbers.size()));
    if (r.args[6].numbers.size() != nfloat)
        c.fail(r.args[6].loc, fmt::format("nargs call for {} float arguments, given {}", nfloat,
                                          r.args[6].numbers.size()));
    return c.ok() ? out : std::nullopt;
}

}  // namespace

size_t PrimvarCounts::of(StorageClass storage) const {
    switch (storage) {
        case StorageClass::constant:
            return constant;
        case StorageClass::uniform:
            return uniform;
        case StorageClass::varying:
            return varying;
        case StorageClass::vertex:
            return vertex;
        case StorageClass::facevarying:
            return facevarying;
        case StorageClass::facevertex:
            return facevertex;
    }
    return 1;
}

bool is_primitive_request(std::string_view name) {
    return is_quadric(name) ||
           std::find(std::begin(k_others), std::end(k_others), name) != std::end(k_others);
}

std::optional<PrimvarCounts> primvar_counts(const Request& r, BasisSteps steps,
                                            Diagnostics& diagnostics) {
    Counter c(r, diagnostics);
    const std::string_view name = r.name;
    if (is_quadric(name)) {
        PrimvarCounts out;
        out.varying = out.vertex = out.facevarying = out.facevertex = 4;  // corners of (u,v)
        return out;
    }
    if (name == "Curves") return curves(r, steps, c);
    if (name == "PointsPolygons") return c.mesh(0, 1, 3);
    if (name == "SubdivisionMesh" || name == "HierarchicalSubdivisionMesh")
        return subdivision(r, c);
    if (name == "PatchMesh") return patch_mesh(r, steps, c);
    if (name == "NuPatch") return nu_patch(r, c);
    if (name == "Polygon" || name == "Points") {
        const std::optional<size_t> n = c.positions(false);
        if (!n) return std::nullopt;
        if (name == "Polygon" && *n < 3) {
            c.fail(r.loc, fmt::format("a polygon needs at least 3 vertices, given {}", *n));
            return std::nullopt;
        }
        PrimvarCounts out;
        out.varying = out.vertex = out.facevarying = out.facevertex = *n;
        return out;
    }
    if (name == "GeneralPolygon") {
        const std::vector<int>* loops = c.ints(0, 3);
        if (!loops) return std::nullopt;
        PrimvarCounts out;
        out.varying = out.vertex = out.facevarying = out.facevertex = c.sum(*loops);
        return out;
    }
    if (name == "PointsGeneralPolygons") {
        const std::vector<int>* nloops = c.ints(0, 1);
        const std::vector<int>* nverts = c.ints(1, 3);
        if (!nloops || !nverts) return std::nullopt;
        if (c.sum(*nloops) != nverts->size()) {
            c.fail(r.args[1].loc, fmt::format("the polygons have {} loops but {} loop sizes are "
                                              "given",
                                              c.sum(*nloops), nverts->size()));
            return std::nullopt;
        }
        std::optional<PrimvarCounts> out = c.mesh(1, 2, 3);
        if (out) out->uniform = nloops->size();
        return out;
    }
    if (name == "Patch") {
        const std::optional<int> cubic = c.choice(0, "bilinear", "bicubic");
        if (!cubic) return std::nullopt;
        PrimvarCounts out;
        out.varying = out.facevarying = out.facevertex = 4;
        out.vertex = *cubic ? 16 : 4;
        return out;
    }
    if (name == "Blobby") {
        const std::optional<int> nleaf = c.integer(0, 0);
        if (!nleaf) return std::nullopt;
        PrimvarCounts out;
        out.varying = out.vertex = out.facevarying = out.facevertex = size_t(*nleaf);
        return out;
    }
    return std::nullopt;
}

bool check_primvar_counts(const Request& r, BasisSteps steps, Diagnostics& diagnostics) {
    if (!is_primitive_request(r.name)) return true;
    const int errors = diagnostics.error_count();
    const std::optional<PrimvarCounts> counts = primvar_counts(r, steps, diagnostics);
    if (!counts) return diagnostics.error_count() == errors;
    const bool needs_p = !is_quadric(r.name) && r.name != "Blobby";
    if (needs_p && r.name != "Polygon" && r.name != "Points" && r.name != "PointsPolygons" &&
        r.name != "PointsGeneralPolygons" && r.name != "SubdivisionMesh" &&
        r.name != "HierarchicalSubdivisionMesh") {
        // Positions are checked here for the primitives whose counts did not need them.
        Counter c(r, diagnostics);
        if (!c.positions(r.name == "Patch" || r.name == "PatchMesh")) return false;
    }
    bool ok = true;
    for (const Param& p : r.params.all()) {
        const size_t elements = counts->of(p.decl.storage);
        const size_t per = static_cast<size_t>(p.decl.floats_per_element());
        if (p.value_count() == elements * per) continue;
        diagnostics.error(
            p.loc, r.name,
            fmt::format("parameter \"{}\" ({}) has {} values, expected {} ({} {} "
                        "element{} of {})",
                        p.decl.name, describe(p.decl), p.value_count(), elements * per, elements,
                        to_string(p.decl.storage), elements == 1 ? "" : "s", per));
        ok = false;
    }
    return ok;
}

}  // namespace tress::rib
