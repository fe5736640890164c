// `tress groom`: writes deterministic procedural hair as a RIB Curves fragment (reyes/groom.h)
// so that test scenes of any size can be made, e.g.
//   tress groom -o hair.rib --style wavy --strands 100000 --segments 5 --sphere 1
#include <fmt/format.h>

#include <chrono>
#include <map>
#include <memory>

#include "reyes/cli.h"
#include "reyes/groom.h"
#include "reyes/util/log.h"

namespace tress::cli {

namespace {

struct GroomArgs {
    GroomOptions options;
    std::string output, style = "straight", basis = "bezier";
    std::vector<float> color;
    bool gzip = false;
    int segments = 0;
};

int run_groom(GroomArgs& args, const std::string& command) {
    GroomOptions& o = args.options;
    static const std::map<std::string, GroomStyle> styles{{"straight", GroomStyle::straight},
                                                          {"wavy", GroomStyle::wavy},
                                                          {"curly", GroomStyle::curly}};
    static const std::map<std::string, GroomBasis> bases{{"bezier", GroomBasis::bezier},
                                                         {"b-spline", GroomBasis::b_spline},
                                                         {"catmull-rom", GroomBasis::catmull_rom},
                                                         {"linear", GroomBasis::linear}};
    o.style = styles.at(args.style);  // CLI11 has checked the names
    o.basis = bases.at(args.basis);
    // Curls need more segments per strand than straight hair to be resolved.
    o.segments = args.segments > 0              ? args.segments
                 : o.style == GroomStyle::curly ? 24
                 : o.style == GroomStyle::wavy  ? 8
                                                : 5;
    if (!args.color.empty()) o.color = {args.color[0], args.color[1], args.color[2]};
    o.command = command;
    const auto start = std::chrono::steady_clock::now();
    if (auto err = write_groom(o, args.output, args.gzip)) {
        log::error("{}", *err);
        return 1;
    }
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    log::info("wrote {} strands ({} CVs each) to {} in {:.2f} s", o.strands,
              groom_cv_count(o.basis, o.segments), args.output, seconds);
    return 0;
}

}  // namespace

void add_groom_command(CLI::App& app, int* exit_code) {
    auto args = std::make_shared<GroomArgs>();
    GroomOptions& o = args->options;
    CLI::App* cmd = app.add_subcommand("groom", "Write procedural hair as RIB Curves");
    cmd->add_option("-o,--output", args->output, "Output RIB fragment (for ReadArchive)")
        ->required();
    cmd->add_option("--style", args->style, "Strand shape")
        ->check(CLI::IsMember({"straight", "wavy", "curly"}))
        ->capture_default_str();
    cmd->add_option("--strands", o.strands, "Number of strands")->capture_default_str();
    cmd->add_option("--length", o.length, "Strand length (world units)")->capture_default_str();
    cmd->add_option("--length-variation", o.length_variation,
                    "Relative per-strand length variation, in [0, 1)")
        ->capture_default_str();
    cmd->add_option("--root-width", o.root_width, "Width at the root")->capture_default_str();
    cmd->add_option("--tip-width", o.tip_width, "Width at the tip")->capture_default_str();
    cmd->add_option("--seed", o.seed, "Random seed")->capture_default_str();
    cmd->add_option("--segments", args->segments,
                    "Curve segments per strand (default: straight 5, wavy 8, curly 24)");
    auto* sphere = cmd->add_option("--sphere", o.sphere_radius,
                                   "Root on a sphere of this radius at the origin (default 1)");
    cmd->add_option("--cap-angle", o.cap_angle_deg,
                    "Half-angle in degrees of the sphere cap around +y (180: whole sphere)")
        ->capture_default_str();
    cmd->add_option("--scalp", o.scalp, "Root on the PointsPolygons/Polygon mesh of this RIB")
        ->check(CLI::ExistingFile)
        ->excludes(sphere);
    cmd->add_option("--basis", args->basis, "Curve basis")
        ->check(CLI::IsMember({"bezier", "b-spline", "catmull-rom", "linear"}))
        ->capture_default_str();
    cmd->add_option("--gravity", o.gravity, "Droop: fraction of the turn towards -y at the tip")
        ->capture_default_str();
    cmd->add_option("--tilt", o.tilt, "Random tilt of growth directions")->capture_default_str();
    cmd->add_option("--amplitude", o.amplitude,
                    "Wave/curl amplitude as a fraction of length (default: the style's)");
    cmd->add_option("--frequency", o.frequency, "Waves or turns per strand (default: the style's)");
    cmd->add_option("--color", args->color, "Base colour r g b for --color-variation")->expected(3);
    cmd->add_option("--color-variation", o.color_variation,
                    "Per-strand \"uniform color Cs\": base times a factor in [1-v, 1+v]")
        ->capture_default_str();
    cmd->add_option("--phi-g-variation", o.phi_g_variation_deg,
                    "Per-strand \"uniform float phiG\" uniform in [-v, v] degrees (0: off)")
        ->capture_default_str();
    cmd->add_option("--batch", o.curves_per_request, "Curves per Curves request")
        ->capture_default_str();
    cmd->add_flag("--gzip", args->gzip, "Write gzip-compressed RIB");
    // The header of the written RIB records the command exactly as it was typed.
    cmd->callback([args, exit_code] { *exit_code = run_groom(*args, command_line()); });
}

}  // namespace tress::cli
