// Procedural hair for test scenes of any size: `tress groom` writes strands as RIB Curves
// (RISpec 3.2 §5.6) in a fragment for ReadArchive. Roots are sampled uniformly by area on the
// upper cap of a sphere (+y up) or on the triangles/quads of a scalp mesh read from RIB; each
// strand grows along its root normal, droops under gravity (-y), gets a style-dependent wave
// (planar sine) or curl (helix) around its centre line, and tapers from root to tip width.
// Every strand's random numbers are seeded from (seed, strand index) alone, so output is
// byte-identical for any thread count and strand i is the same whatever the strand count.
// Functions are pure apart from write_groom's file; safe to call from any thread.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "reyes/util/math.h"

namespace tress {

enum class GroomStyle { straight, wavy, curly };
enum class GroomBasis { bezier, b_spline, catmull_rom, linear };

struct GroomOptions {
    GroomStyle style = GroomStyle::straight;
    GroomBasis basis = GroomBasis::bezier;
    int strands = 1000;
    /// Strand length along the curve before waves/curls, world units; each strand's length is
    /// scaled by a uniform factor in [1 - length_variation, 1 + length_variation].
    float length = 1.0f;
    float length_variation = 0.1f;
    /// Curve widths (RIB "width", world units) at root and tip, linear in between.
    float root_width = 0.01f, tip_width = 0.002f;
    uint64_t seed = 1;
    /// Cubic segments per strand (linear: line segments); the CV count follows from the basis.
    int segments = 5;
    /// Root sphere radius (world units, centred at the origin) and half-angle of the cap
    /// around +y (degrees; 180 covers the whole sphere). Ignored when `scalp` is set.
    float sphere_radius = 1.0f;
    float cap_angle_deg = 60.0f;
    /// RIB file with PointsPolygons/Polygon requests to root the strands on (object space;
    /// transforms in it are ignored); empty: the sphere.
    std::string scalp;
    /// Gravity droop: how far the growth direction turns towards -y by the tip (0 = none).
    float gravity = 0.5f;
    /// Random tilt of each strand's growth direction away from the normal (radians-ish scale).
    float tilt = 0.15f;
    /// Wave amplitude (fraction of strand length) and count along the strand; 0: the style's
    /// default (wavy 0.04 and 3, curly 0.025 and 8 turns, straight has none).
    float amplitude = 0.0f, frequency = 0.0f;
    /// Base colour; with color_variation > 0 every strand gets "uniform color Cs" of base
    /// times a uniform factor in [1 - v, 1 + v] (v in [0, 1]).
    Color3f color{0.30f, 0.18f, 0.10f};
    float color_variation = 0.0f;
    /// With phi_g_variation_deg > 0 every strand gets "uniform float phiG", uniform in
    /// [-v, v] degrees (a hair shading parameter variation).
    float phi_g_variation_deg = 0.0f;
    /// Curves per Curves request.
    int curves_per_request = 1000;
    /// The command recorded in the ## header.
    std::string command;
};

/// A root position and its outward unit normal.
struct GroomRoot {
    Vec3f position;
    Vec3f normal;
};

/// One strand as written: control vertices (vertex class), widths (varying class, one per
/// segment end), colour and phiG (uniform).
struct Strand {
    std::vector<Vec3f> cvs;
    std::vector<float> widths;
    Color3f color{0.0f};
    float phi_g_deg = 0.0f;
};

/// Triangles to root strands on. Face normals are made to point away from the mesh's
/// area-weighted centroid (faces in a plane through it keep the right-hand-rule normal of their
/// vertex order), which suits heads and scalp caps whatever their winding.
struct ScalpMesh {
    std::vector<Vec3f> positions;
    std::vector<int> triangles;  ///< three position indices per triangle
};

/// Control vertices per strand: bezier 3k+1, b-spline and catmull-rom k+3 (a phantom CV at
/// each end so the curve starts at the root and ends at the tip), linear k+1.
int groom_cv_count(GroomBasis basis, int segments);
/// Varying values per strand (widths): k+1 for every basis.
int groom_varying_count(GroomBasis basis, int segments);
/// The point where the curve of `cvs` starts (RIB evaluation of the basis at the first
/// segment's t = 0), for checking roots.
Vec3f groom_curve_start(GroomBasis basis, const std::vector<Vec3f>& cvs);

/// Checks ranges (positive counts, length, radius; variations in range); returns a message.
std::optional<std::string> validate_groom_options(const GroomOptions& options);

/// Reads the triangles of every PointsPolygons and Polygon in a RIB file (quads and larger
/// polygons are fanned). Returns an error naming the file on read errors or when it holds no
/// polygon with area.
std::optional<std::string> load_scalp(const std::string& path, ScalpMesh& mesh);

/// Root generator: uniform by area on the sphere cap or on the mesh.
class GroomRoots {
  public:
    explicit GroomRoots(const GroomOptions& options, const ScalpMesh* scalp = nullptr);
    /// Maps three uniform numbers in [0, 1) to a root.
    GroomRoot sample(float u0, float u1, float u2) const;

  private:
    const ScalpMesh* m_scalp;
    float m_radius, m_cos_cap;
    std::vector<float> m_cdf;  ///< cumulative triangle areas, normalised to end at 1
    std::vector<Vec3f> m_normals;
};

/// Strand `index` (deterministic from options.seed and index alone).
Strand make_strand(const GroomOptions& options, const GroomRoots& roots, int index);

/// The whole RIB fragment as text (for tests and small grooms).
std::string groom_rib(const GroomOptions& options, const GroomRoots& roots);

/// Writes the RIB fragment to `path` (gzip-compressed with `gzip`), formatting batches of
/// strands in parallel. Returns an error naming the file (or the scalp) on failure.
std::optional<std::string> write_groom(const GroomOptions& options, const std::string& path,
                                       bool gzip);

}  // namespace tress
