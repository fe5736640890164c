// The signature table, written as one compact line per request: "name:kind" words where the kind
// is n (number), s (string), N (number array), S (string array), fK (K numbers, bracketed or
// not), h (handle: number or string), b (basis name or matrix); a trailing '?' makes the
// argument optional. A final '+' on the line means a parameter list follows.
#include "reyes/rib/signatures.h"

#include <charconv>
#include <unordered_map>

#include "reyes/util/check.h"

namespace tress::rib {

namespace {

struct Line {
    std::string_view request;
    std::string_view args;
};

// clang-format off
constexpr Line k_lines[] = {
    {"version", "version:n"},
    {"Declare", "name:s declaration:s"},
    // Options: camera, image and display.
    {"Format", "xresolution:n yresolution:n pixelaspectratio:n"},
    {"FrameAspectRatio", "aspect:n"},
    {"ScreenWindow", "left:n right:n bottom:n top:n"},
    {"CropWindow", "xmin:n xmax:n ymin:n ymax:n"},
    {"Projection", "name:s +"},
    {"Clipping", "near:n far:n"},
    {"ClippingPlane", "x:n y:n z:n nx:n ny:n nz:n"},
    {"DepthOfField", "fstop:n? focallength:n? focaldistance:n?"},
    {"Shutter", "opentime:n closetime:n"},
    {"PixelSamples", "xsamples:n ysamples:n"},
    {"PixelVariance", "variation:n"},
    {"PixelFilter", "filter:s xwidth:n ywidth:n"},
    {"Exposure", "gain:n gamma:n"},
    {"Quantize", "type:s one:n min:n max:n dither:n"},
    {"Display", "name:s type:s mode:s +"},
    {"DisplayChannel", "channel:s +"},
    {"Hider", "type:s +"},
    {"ColorSamples", "nRGB:N RGBn:N"},
    {"RelativeDetail", "relativedetail:n"},
    {"Option", "name:s +"},
    {"Camera", "name:s +"},
    {"Imager", "name:s +"},
    {"DisplayFilter", "name:s handle:s +"},
    {"SampleFilter", "name:s handle:s +"},
    {"Integrator", "name:s handle:s +"},
    // Structure.
    {"FrameBegin", "frame:n?"},
    {"FrameEnd", ""},
    {"WorldBegin", ""},
    {"WorldEnd", ""},
    {"AttributeBegin", ""},
    {"AttributeEnd", ""},
    {"TransformBegin", ""},
    {"TransformEnd", ""},
    {"SolidBegin", "operation:s"},
    {"SolidEnd", ""},
    {"ObjectBegin", "handle:h"},
    {"ObjectEnd", ""},
    {"ObjectInstance", "handle:h"},
    {"MotionBegin", "times:N"},
    {"MotionEnd", ""},
    {"ArchiveBegin", "name:s +"},
    {"ArchiveEnd", ""},
    {"ResourceBegin", ""},
    {"ResourceEnd", ""},
    {"Resource", "handle:s type:s +"},
    {"IfBegin", "condition:s"},
    {"ElseIf", "condition:s"},
    {"Else", ""},
    {"IfEnd", ""},
    {"ErrorHandler", "name:s"},
    // Attributes and transforms.
    {"Attribute", "name:s +"},
    {"Identity", ""},
    {"Transform", "matrix:f16"},
    {"ConcatTransform", "matrix:f16"},
    {"Translate", "dx:n dy:n dz:n"},
    {"Rotate", "angle:n dx:n dy:n dz:n"},
    {"Scale", "sx:n sy:n sz:n"},
    {"Skew", "angle:n dx1:n dy1:n dz1:n dx2:n dy2:n dz2:n"},
    {"Perspective", "fov:n"},
    {"CoordinateSystem", "space:s"},
    {"ScopedCoordinateSystem", "space:s"},
    {"CoordSysTransform", "space:s"},
    {"Orientation", "orientation:s"},
    {"ReverseOrientation", ""},
    {"Sides", "nsides:n"},
    {"Color", "color:f3"},
    {"Opacity", "opacity:f3"},
    {"Matte", "onoff:n"},
    {"TextureCoordinates", "s1:n t1:n s2:n t2:n s3:n t3:n s4:n t4:n"},
    {"ShadingRate", "size:n"},
    {"ShadingInterpolation", "type:s"},
    {"Surface", "name:s +"},
    {"Displacement", "name:s +"},
    {"Atmosphere", "name:s +"},
    {"Interior", "name:s +"},
    {"Exterior", "name:s +"},
    {"Deformation", "name:s +"},
    {"Shader", "name:s handle:s +"},
    {"Bxdf", "name:s handle:s +"},
    {"Pattern", "name:s handle:s +"},
    {"LightSource", "name:s handle:h +"},
    {"AreaLightSource", "name:s handle:h +"},
    {"Light", "name:s handle:s +"},
    {"Illuminate", "light:h onoff:n"},
    {"Basis", "ubasis:b ustep:n vbasis:b vstep:n"},
    {"Bound", "bound:f6"},
    {"Detail", "bound:f6"},
    {"DetailRange", "minvisible:n lowertransition:n uppertransition:n maxvisible:n"},
    {"GeometricApproximation", "type:s value:n"},
    // Geometry.
    {"Polygon", "+"},
    {"GeneralPolygon", "nvertices:N +"},
    {"PointsPolygons", "nvertices:N vertices:N +"},
    {"PointsGeneralPolygons", "nloops:N nvertices:N vertices:N +"},
    {"Patch", "type:s +"},
    {"PatchMesh", "type:s nu:n uwrap:s nv:n vwrap:s +"},
    {"NuPatch", "nu:n uorder:n uknot:N umin:n umax:n nv:n vorder:n vknot:N vmin:n vmax:n +"},
    {"TrimCurve", "ncurves:N order:N knot:N min:N max:N n:N u:N v:N w:N"},
    {"SubdivisionMesh",
     "scheme:s nvertices:N vertices:N tags:S? nargs:N? intargs:N? floatargs:N? +"},
    {"HierarchicalSubdivisionMesh",
     "scheme:s nvertices:N vertices:N tags:S nargs:N intargs:N floatargs:N stringargs:S +"},
    {"Sphere", "radius:n zmin:n zmax:n thetamax:n +"},
    {"Cone", "height:n radius:n thetamax:n +"},
    {"Cylinder", "radius:n zmin:n zmax:n thetamax:n +"},
    {"Hyperboloid", "x1:n y1:n z1:n x2:n y2:n z2:n thetamax:n +"},
    {"Paraboloid", "rmax:n zmin:n zmax:n thetamax:n +"},
    {"Disk", "height:n radius:n thetamax:n +"},
    {"Torus", "majorradius:n minorradius:n phimin:n phimax:n thetamax:n +"},
    {"Points", "+"},
    {"Curves", "type:s nvertices:N wrap:s +"},
    {"Blobby", "nleaf:n code:N floats:N strings:S +"},
    {"Geometry", "type:s +"},
    {"Procedural", "type:s args:S bound:f6"},
    {"Procedural2", "generator:s bound:s +"},
    {"ReadArchive", "filename:s +"},
    // Textures.
    {"MakeTexture", "picture:s texture:s swrap:s twrap:s filter:s swidth:n twidth:n +"},
    {"MakeBump", "picture:s texture:s swrap:s twrap:s filter:s swidth:n twidth:n +"},
    {"MakeLatLongEnvironment", "picture:s texture:s filter:s swidth:n twidth:n +"},
    {"MakeCubeFaceEnvironment",
     "px:s nx:s py:s ny:s pz:s nz:s texture:s fov:n filter:s swidth:n twidth:n +"},
    {"MakeShadow", "picture:s texture:s +"},
    {"MakeBrickMap", "pointclouds:S brickmap:s +"},
};
// clang-format on

ArgSpec parse_arg(std::string_view word) {
    const size_t colon = word.find(':');
    TRESS_CHECK(colon != std::string_view::npos && colon + 1 < word.size());
    ArgSpec spec;
    spec.name = word.substr(0, colon);
    std::string_view kind = word.substr(colon + 1);
    if (kind.back() == '?') {
        spec.optional = true;
        kind.remove_suffix(1);
    }
    switch (kind[0]) {
        case 'n':
            spec.kind = ArgKind::number;
            break;
        case 's':
            spec.kind = ArgKind::string;
            break;
        case 'N':
            spec.kind = ArgKind::number_array;
            break;
        case 'S':
            spec.kind = ArgKind::string_array;
            break;
        case 'h':
            spec.kind = ArgKind::handle;
            break;
        case 'b':
            spec.kind = ArgKind::basis;
            break;
        case 'f': {
            spec.kind = ArgKind::fixed_numbers;
            std::from_chars(kind.data() + 1, kind.data() + kind.size(), spec.count);
            TRESS_CHECK(spec.count > 0);
            break;
        }
        default:
            TRESS_CHECK(false);
    }
    return spec;
}

std::vector<Signature> build_table() {
    std::vector<Signature> table;
    for (const Line& line : k_lines) {
        Signature sig;
        sig.request = line.request;
        std::string_view rest = line.args;
        while (!rest.empty()) {
            const size_t space = rest.find(' ');
            const std::string_view word = rest.substr(0, space);
            rest = space == std::string_view::npos ? std::string_view() : rest.substr(space + 1);
            if (word.empty()) continue;
            if (word == "+") {
                sig.params = true;
            } else {
                sig.args.push_back(parse_arg(word));
            }
        }
        table.push_back(std::move(sig));
    }
    return table;
}

}  // namespace

size_t Signature::required_count() const {
    size_t n = 0;
    while (n < args.size() && !args[n].optional) ++n;
    return n;
}

const std::vector<Signature>& all_signatures() {
    static const std::vector<Signature> table = build_table();
    return table;
}

const Signature* find_signature(std::string_view request) {
    static const std::unordered_map<std::string_view, const Signature*> index = [] {
        std::unordered_map<std::string_view, const Signature*> m;
        for (const Signature& s : all_signatures()) m.emplace(s.request, &s);
        return m;
    }();
    const auto it = index.find(request);
    return it == index.end() ? nullptr : it->second;
}

}  // namespace tress::rib
