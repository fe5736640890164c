// `tress bsdf`: the hair BSDF (shading/hair_sadeghi, Sadeghi et al. 2010 with ISHair sampling, Ou et
// al. 2012) from the command line, with the same parameter names and units as the RIB layer.
//   eval    reads "theta_r theta_i phi" (radians) lines on stdin, prints one JSON object per line;
//   sample  prints N lines "theta_i phi pdf f_r f_g f_b lobe" for one theta_r and strategy;
//   plot    writes a PNG grid (rows R, TT, TRT, G, total; columns f cos, ISHair sample histogram,
//           pdf) over (theta_i, phi), so the lobes and the sampler can be compared by eye.
// Angles follow shading/bsdf.h (theta from the normal plane, phi relative azimuth, 0 = backscatter).
#include "reyes/cli.h"

#include "reyes/util/hash.h"
#include "reyes/util/log.h"
#include "shading/hair_sadeghi.h"
#include "shading/uniform_sphere.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace tress::cli {

namespace {

struct BsdfOptions {
    std::vector<std::string> sets;
    double theta_r = 0.0;
    int64_t n = 1000;
    uint64_t seed = 1;
    std::string strategy = "ishair";
    std::string output = "lobes.png";
    int64_t plot_samples = 2'000'000;
};

/// Applies every --set NAME=VALUE[,VALUE...]; prints errors and range warnings to stderr.
bool parse_sets(const std::vector<std::string>& sets, HairArtistParams& params) {
    bool ok = true;
    for (const std::string& s : sets) {
        const size_t eq = s.find('=');
        if (eq == std::string::npos || eq == 0) {
            log::error("--set {}: expected NAME=VALUE", s);
            ok = false;
            continue;
        }
        const std::string name = s.substr(0, eq);
        std::vector<float> values;
        std::stringstream list(s.substr(eq + 1));
        std::string item;
        bool parsed = true;
        while (std::getline(list, item, ',')) {
            char* end = nullptr;
            const float v = std::strtof(item.c_str(), &end);
            if (item.empty() || end != item.c_str() + item.size()) {
                parsed = false;
                break;
            }
            values.push_back(v);
        }
        if (!parsed || values.empty()) {
            log::error("--set {}: \"{}\" is not a number or a comma-separated list", s,
                       s.substr(eq + 1));
            ok = false;
            continue;
        }
        if (const auto message = set_hair_param(params, name, values)) {
            log::error("--set {}: {}", s, *message);
            ok = false;
        }
    }
    for (const std::string& m : check_ranges(params)) log::warning("{}", m);
    return ok;
}

std::string json_colour(const Color3f& c) {
    return fmt::format("[{:.9g},{:.9g},{:.9g}]", c.x, c.y, c.z);
}

int run_eval(const BsdfOptions& o) {
    HairArtistParams artist;
    if (!parse_sets(o.sets, artist)) return 2;
    const HairParams params = resolve(artist);
    std::string line;
    int line_number = 0, errors = 0;
    double cached_theta_r = NAN;
    SadeghiHair hair = SadeghiHair::from_theta_r(params, 0.0f);
    while (std::getline(std::cin, line)) {
        ++line_number;
        const size_t first = line.find_first_not_of(" \t\r");
        if (first == std::string::npos || line[first] == '#') continue;
        std::istringstream in(line);
        double theta_r, theta_i, phi;
        std::string rest;
        if (!(in >> theta_r >> theta_i >> phi) || (in >> rest) || !std::isfinite(theta_r) ||
            !std::isfinite(theta_i) || !std::isfinite(phi)) {
            log::error("<stdin>:{}: expected three finite numbers \"theta_r theta_i phi\" "
                       "(radians), got \"{}\"",
                       line_number, line);
            ++errors;
            continue;
        }
        if (theta_r != cached_theta_r) {
            hair = SadeghiHair::from_theta_r(params, static_cast<float>(theta_r));
            cached_theta_r = theta_r;
        }
        const SadeghiHair::Eval e =
            hair.eval_angles(static_cast<float>(theta_i), static_cast<float>(phi));
        std::string lobes;
        for (int k = 0; k < k_hair_lobe_count; ++k)
            lobes += fmt::format("{}\"{}\":{}", k ? "," : "", k_hair_lobe_names[k],
                                 json_colour(e.lobes[k]));
        std::printf("{\"f\":%s,\"lobes\":{%s},\"pdf\":%.9g}\n", json_colour(e.f).c_str(),
                    lobes.c_str(), e.pdf);
    }
    return errors ? 1 : 0;
}

int run_sample(const BsdfOptions& o) {
    HairArtistParams artist;
    if (!parse_sets(o.sets, artist)) return 2;
    const std::optional<HairStrategy> strategy = parse_hair_strategy(o.strategy);
    if (!strategy) {
        log::error("--strategy {}: expected ishair or uniform", o.strategy);
        return 2;
    }
    const SadeghiHair hair =
        SadeghiHair::from_theta_r(resolve(artist), static_cast<float>(o.theta_r));
    const UniformSphereHair uniform(hair);
    Pcg32 rng(o.seed);
    for (int64_t i = 0; i < o.n; ++i) {
        const Vec2f u(rng.next_float(), rng.next_float());
        const BsdfSample s =
            *strategy == HairStrategy::ishair ? hair.sample(u) : uniform.sample(u);
        const HairAngles a = hair.angles(s.wi);
        std::printf("%.9g %.9g %.9g %.9g %.9g %.9g %s\n", a.theta_i, a.phi, s.pdf, s.f.x, s.f.y,
                    s.f.z, s.lobe >= 0 ? k_hair_lobe_names[s.lobe] : "-");
    }
    return 0;
}

/// A perceptual-ish ramp (black, blue, magenta, orange, white) for values in [0, 1].
Color3f ramp(float t) {
    static const Color3f stops[] = {{0.0f, 0.0f, 0.0f}, {0.1f, 0.1f, 0.6f}, {0.7f, 0.1f, 0.6f},
                                    {1.0f, 0.6f, 0.1f}, {1.0f, 1.0f, 1.0f}};
    t = std::clamp(t, 0.0f, 1.0f) * 4.0f;
    const int i = std::min(static_cast<int>(t), 3);
    return glm::mix(stops[i], stops[i + 1], t - static_cast<float>(i));
}

/// Log tone map: 0 -> 0, max -> 1, three decades visible.
float tone(float v, float max_value) {
    if (!(max_value > 0.0f) || !(v > 0.0f)) return 0.0f;
    return std::log1p(1000.0f * v / max_value) / std::log1p(1000.0f);
}

int run_plot(const BsdfOptions& o) {
    HairArtistParams artist;
    if (!parse_sets(o.sets, artist)) return 2;
    if (o.plot_samples < 1) {
        log::error("--samples must be positive");
        return 2;
    }
    const HairParams params = resolve(artist);
    const SadeghiHair hair =
        SadeghiHair::from_theta_r(params, radians(static_cast<float>(o.theta_r)));
    constexpr int pw = 360, ph = 180, gap = 6, label_w = 60, header_h = 44;
    constexpr int rows = k_hair_lobe_count + 1, cols = 3;
    const int width = label_w + cols * pw + (cols - 1) * gap + gap;
    const int height = header_h + rows * ph + (rows - 1) * gap + gap;

    // Per panel: densities over (theta_i, phi) with theta_i = +pi/2 at the top, phi = -pi left.
    const size_t cells = static_cast<size_t>(pw) * ph;
    std::vector<std::vector<float>> fcos(rows, std::vector<float>(cells, 0.0f));
    std::vector<std::vector<float>> hist(rows, std::vector<float>(cells, 0.0f));
    std::vector<std::vector<float>> density(rows, std::vector<float>(cells, 0.0f));
    const float dtheta = k_pi / ph, dphi = k_two_pi / pw;
    for (int y = 0; y < ph; ++y) {
        const float theta_i = k_pi_over_2 - (y + 0.5f) * dtheta;
        for (int x = 0; x < pw; ++x) {
            const float phi = -k_pi + (x + 0.5f) * dphi;
            const Vec3f wi = hair.direction(theta_i, phi);
            const SadeghiHair::Eval e = hair.eval(wi);
            const size_t c = static_cast<size_t>(y) * pw + x;
            // Densities in (theta_i, phi): pdf per solid angle times cos(theta_i).
            for (int k = 0; k < k_hair_lobe_count; ++k) {
                fcos[k][c] = luminance(e.lobes[k]) * e.cos_term;
                density[k][c] = hair.lobe_pdf(static_cast<HairLobe>(k), wi) * e.cos_term;
            }
            fcos[rows - 1][c] = luminance(e.f) * e.cos_term;
            density[rows - 1][c] = e.pdf * e.cos_term;
        }
    }
    Pcg32 rng(o.seed);
    std::array<int64_t, k_hair_lobe_count> per_lobe{};
    for (int64_t i = 0; i < o.plot_samples; ++i) {
        const BsdfSample s = hair.sample(Vec2f(rng.next_float(), rng.next_float()));
        if (!(s.pdf > 0.0f)) continue;
        const HairAngles a = hair.angles(s.wi);
        const int y = std::clamp(static_cast<int>((k_pi_over_2 - a.theta_i) / dtheta), 0, ph - 1);
        const int x = std::clamp(static_cast<int>((a.phi + k_pi) / dphi), 0, pw - 1);
        const size_t c = static_cast<size_t>(y) * pw + x;
        hist[s.lobe][c] += 1.0f;
        hist[rows - 1][c] += 1.0f;
        ++per_lobe[s.lobe];
    }
    const float cell_area = dtheta * dphi;
    for (int r = 0; r < rows; ++r) {
        const double n = r < k_hair_lobe_count ? static_cast<double>(per_lobe[r])
                                               : static_cast<double>(o.plot_samples);
        for (float& v : hist[r]) v = n > 0 ? static_cast<float>(v / (n * cell_area)) : 0.0f;
    }

    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf image(spec);
    OIIO::ImageBufAlgo::fill(image, {0.12f, 0.12f, 0.12f});
    auto draw = [&](int col, int row, const std::vector<float>& values, float max_value) {
        const int x0 = label_w + col * (pw + gap), y0 = header_h + row * (ph + gap);
        for (int y = 0; y < ph; ++y) {
            for (int x = 0; x < pw; ++x) {
                Color3f c = ramp(tone(values[static_cast<size_t>(y) * pw + x], max_value));
                // Guides at theta_i = 0 and phi = 0, +-pi/2.
                if (y == ph / 2 || x == pw / 2 || x == pw / 4 || x == 3 * pw / 4)
                    c = glm::mix(c, Color3f(0.5f), 0.5f);
                image.setpixel(x0 + x, y0 + y, &c.x);
            }
        }
    };
    for (int r = 0; r < rows; ++r) {
        float max_f = 0.0f, max_p = 0.0f;
        for (size_t c = 0; c < cells; ++c) {
            max_f = std::max(max_f, fcos[r][c]);
            max_p = std::max({max_p, density[r][c], hist[r][c]});
        }
        // The histogram and the pdf share one scale so they can be compared directly.
        draw(0, r, fcos[r], max_f);
        draw(1, r, hist[r], max_p);
        draw(2, r, density[r], max_p);
    }

    // Labels; missing fonts only lose the text.
    const char* font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
    const float white[3] = {1.0f, 1.0f, 1.0f};
    bool text_ok = true;
    auto text = [&](int x, int y, const std::string& s, int size) {
        if (text_ok)
            text_ok = OIIO::ImageBufAlgo::render_text(image, x, y, s, size, font, white);
    };
    text(label_w, 18,
         fmt::format("theta_r = {:g} deg, {} ISHair samples; panels: theta_i +90 (top) .. -90, "
                     "phi -180 (left) .. 180; log tone map",
                     o.theta_r, o.plot_samples),
         14);
    const char* headers[cols] = {"f cos(theta_i)", "ISHair histogram", "pdf (same scale)"};
    for (int c = 0; c < cols; ++c) text(label_w + c * (pw + gap) + 4, header_h - 6, headers[c], 14);
    for (int r = 0; r < rows; ++r) {
        const std::string name = r < k_hair_lobe_count ? k_hair_lobe_names[r] : "total";
        const std::string p =
            r < k_hair_lobe_count
                ? fmt::format("P={:.2f}", hair.lobe_probability(static_cast<HairLobe>(r)))
                : "";
        text(6, header_h + r * (ph + gap) + ph / 2, name, 16);
        text(6, header_h + r * (ph + gap) + ph / 2 + 18, p, 11);
    }
    if (!text_ok) log::warning("tress bsdf plot: could not render labels ({})", image.geterror());
    if (!image.write(o.output, OIIO::TypeDesc::UINT8)) {
        log::error("tress bsdf plot: cannot write {}: {}", o.output, image.geterror());
        return 1;
    }
    log::info("wrote {}", o.output);
    return 0;
}

}  // namespace

void add_bsdf_command(CLI::App& app, int* exit_code) {
    auto o = std::make_shared<BsdfOptions>();
    CLI::App* bsdf = app.add_subcommand(
        "bsdf", "Evaluate, sample and plot the hair BSDF (Sadeghi 2010, ISHair sampling)");
    bsdf->require_subcommand(1);
    const std::string set_help =
        "Hair parameter NAME=VALUE (RIB names and units: colorR=0.9,0.8,0.7 betaR=7.5 ...)";

    CLI::App* eval = bsdf->add_subcommand(
        "eval", "Read 'theta_r theta_i phi' (radians) lines on stdin, print JSON per line");
    eval->add_option("--set", o->sets, set_help);
    eval->callback([o, exit_code] { *exit_code = run_eval(*o); });

    CLI::App* sample = bsdf->add_subcommand(
        "sample", "Print N samples 'theta_i phi pdf f_r f_g f_b lobe' for one theta_r");
    sample->add_option("--theta-r", o->theta_r, "theta_r in radians")->required();
    sample->add_option("--n", o->n, "Number of samples")->check(CLI::NonNegativeNumber);
    sample->add_option("--seed", o->seed, "Random seed");
    sample->add_option("--strategy", o->strategy, "ishair or uniform");
    sample->add_option("--set", o->sets, set_help);
    sample->callback([o, exit_code] { *exit_code = run_sample(*o); });

    CLI::App* plot = bsdf->add_subcommand(
        "plot", "PNG of f cos, ISHair histogram and pdf over (theta_i, phi), per lobe and total");
    plot->add_option("--theta-r", o->theta_r, "theta_r in DEGREES")->required();
    plot->add_option("-o,--output", o->output, "Output image (PNG)");
    plot->add_option("--samples", o->plot_samples, "Number of ISHair samples for the histogram");
    plot->add_option("--seed", o->seed, "Random seed");
    plot->add_option("--set", o->sets, set_help);
    plot->callback([o, exit_code] { *exit_code = run_plot(*o); });
}

}  // namespace tress::cli
