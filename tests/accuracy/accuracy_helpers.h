// Image comparison against the stored uniform-sampling references (scenes/accuracy/references,
// made by make_references.py there): K renders of a scene per strategy and sample count, their
// statistics per 8x8-pixel block and per pixel, Welch's t-test of block means with the variance
// of BOTH the image under test and the reference estimated from their seeds (Welch 1947), and an
// unbiased mean-squared-error estimate against the reference with the reference's own noise
// subtracted. The false-failure probability of a test is derived from the Student t tail (closed
// form for 7 degrees of freedom, Abramowitz & Stegun 26.7.3) and a binomial count over blocks.
// Renders use seeds 1..K, disjoint from the references' 1001..: one --seed drives both the pixel
// samples and the lighting samples (reyes/render.cpp), and a uniform stream at N samples is a
// prefix of the stream at M > N, so a shared seed would correlate test and reference.
#pragma once

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reyes/output.h"
#include "reyes/render.h"
#include "reyes/scene_builder.h"
#include "reyes/util/hash.h"
#include "shading/integrator.h"

namespace tress::test {

constexpr int k_block = 8;  ///< block edge in pixels

inline std::string accuracy_dir() { return std::string(TRESS_SCENES) + "/accuracy"; }

/// The references' manifest (settings and measured noise).
inline nlohmann::json reference_manifest() {
    std::ifstream f(accuracy_dir() + "/references/manifest.json");
    if (!f) return {};
    return nlohmann::json::parse(f, nullptr, false);
}

/// Statistics of K images of one scene: per pixel and channel, the mean over the images and the
/// sum of squared deviations; per 8x8 block, the mean of R + G + B over its pixels, its mean and
/// sample variance over the images; and the images themselves (for per-render errors).
struct SeedSet {
    int width = 0, height = 0;
    std::vector<std::vector<float>> images;  // RGB, 3 per pixel
    std::vector<double> mean, m2;            // 3 per pixel
    std::vector<double> block_mean, block_m2;
    std::vector<double> total;               // per image: sum of R + G + B

    int count() const { return int(images.size()); }
    int blocks_x() const { return width / k_block; }
    int blocks() const { return (width / k_block) * (height / k_block); }

    /// Adds one render (its R, G, B channels).
    void add(const Image& img) {
        const int r = img.find_channel("R"), g = img.find_channel("G"), b = img.find_channel("B");
        EXPECT_TRUE(r >= 0 && g >= 0 && b >= 0) << "no R, G, B channels";
        if (r < 0 || g < 0 || b < 0) return;
        std::vector<float> rgb(size_t(img.width) * img.height * 3);
        for (int y = 0; y < img.height; ++y)
            for (int x = 0; x < img.width; ++x) {
                const size_t p = size_t(y) * img.width + x;
                rgb[3 * p] = img.at(x, y, r), rgb[3 * p + 1] = img.at(x, y, g);
                rgb[3 * p + 2] = img.at(x, y, b);
            }
        add_rgb(img.width, img.height, std::move(rgb));
    }
    /// Adds one w x h image of interleaved RGB.
    void add_rgb(int w, int h, std::vector<float> rgb) {
        if (images.empty()) {
            width = w, height = h;
            mean.assign(size_t(width) * height * 3, 0.0);
            m2 = mean;
            block_mean.assign(size_t(blocks()), 0.0);
            block_m2 = block_mean;
        }
        EXPECT_EQ(w, width);
        EXPECT_EQ(h, height);
        std::vector<double> blk(size_t(blocks()), 0.0);
        double sum = 0.0;
        for (int y = 0; y < height; ++y)
            for (int x = 0; x < width; ++x)
                for (int c = 0; c < 3; ++c) {
                    const float v = rgb[3 * (size_t(y) * width + x) + c];
                    sum += v;
                    if (x / k_block < blocks_x() && y / k_block < height / k_block)
                        blk[size_t(y / k_block) * blocks_x() + x / k_block] += v;
                }
        images.push_back(std::move(rgb));
        total.push_back(sum);
        const int n = count();
        const auto& im = images.back();
        for (size_t i = 0; i < im.size(); ++i) {
            const double d = im[i] - mean[i];
            mean[i] += d / n;
            m2[i] += d * (im[i] - mean[i]);
        }
        for (size_t i = 0; i < blk.size(); ++i) {
            const double v = blk[i] / (k_block * k_block), d = v - block_mean[i];
            block_mean[i] += d / n;
            block_m2[i] += d * (v - block_mean[i]);
        }
    }
    /// The same renders with pixel (x, y) multiplied by scale(x, y) (the biased surrogates).
    template <typename Scale>
    SeedSet scaled(Scale scale) const {
        SeedSet s;
        for (const auto& im : images) {
            std::vector<float> out = im;
            for (int y = 0; y < height; ++y)
                for (int x = 0; x < width; ++x)
                    for (int c = 0; c < 3; ++c) out[3 * (size_t(y) * width + x) + c] *= scale(x, y);
            s.add_rgb(width, height, std::move(out));
        }
        return s;
    }
    double block_variance(size_t i) const { return count() > 1 ? block_m2[i] / (count() - 1) : 0; }
    /// Mean over pixels and channels of the sample variance of one image.
    double pixel_variance() const {
        double s = 0.0;
        for (double v : m2) s += v / (count() - 1);
        return s / double(m2.size());
    }
    double total_mean() const {
        double s = 0.0;
        for (double t : total) s += t;
        return s / count();
    }
    double total_variance() const {
        const double m = total_mean();
        double s = 0.0;
        for (double t : total) s += (t - m) * (t - m);
        return s / (count() - 1);
    }
};

/// P(|T| > t) for Student's t with 7 degrees of freedom (A&S 26.7.3, odd nu, closed form).
inline double student_t7_two_sided_tail(double t) {
    const double theta = std::atan(std::abs(t) / std::sqrt(7.0));
    const double c = std::cos(theta), s = std::sin(theta);
    const double a = 2.0 / std::numbers::pi * (theta + s * (c + 2.0 / 3.0 * c * c * c +
                                                8.0 / 15.0 * c * c * c * c * c));
    return 1.0 - a;
}

/// P(X > k) for X ~ Binomial(n, p).
inline double binomial_upper_tail(int n, double p, int k) {
    double below = 0.0, term = std::pow(1.0 - p, n);  // P(X = 0)
    for (int i = 0; i <= k; ++i) {
        below += term;
        term *= double(n - i) / double(i + 1) * p / (1.0 - p);
    }
    return std::max(0.0, 1.0 - below);
}

/// Welch's t of two means with estimated variances of the means se_a2 and se_b2.
inline double welch_t(double mean_a, double se_a2, double mean_b, double se_b2) {
    const double se2 = se_a2 + se_b2;
    if (se2 <= 0.0) return mean_a == mean_b ? 0.0 : INFINITY;
    return (mean_a - mean_b) / std::sqrt(se2);
}

/// The agreement test of a strategy's K renders with the reference's K_R renders:
///  - per 8x8 block (of R + G + B), Welch's t; at most `k_allowed_blocks` blocks over k_t_block;
///  - the image total, Welch's t under k_t_total.
/// Both statistics are t-distributed with at least min(K, K_R) - 1 = 7 degrees of freedom
/// (Welch-Satterthwaite), so the t7 tail bounds each false-failure probability.
constexpr double k_t_block = 4.5;
constexpr int k_allowed_blocks = 3;
constexpr double k_t_total = 6.0;
/// A floor on each block's standard error, as a fraction of the brightest reference block: the
/// seeds' sample variance underestimates the variance of a block whose light arrives through
/// rare samples (BSDF or uniform samples finding a small emitter; measured: dim blocks at
/// 0.0038 +- 0.0001 against 0.0064 +- 0.0004), and differences this small are far below the
/// biases the test must catch (2% of everything, 10% of a 16x16 region).
constexpr double k_block_se_floor = 0.002;

struct Agreement {
    int tested = 0, over = 0;
    double worst_t = 0.0, total_t = 0.0, relative_difference = 0.0;
    int worst_block = -1;  ///< index of the block with the largest |t|
    double worst_mean = 0.0, worst_ref = 0.0, worst_se = 0.0, worst_ref_se = 0.0;
    bool pass() const {
        return over <= k_allowed_blocks && std::abs(total_t) <= k_t_total;
    }
    std::string str() const {
        return fmt::format("{} of {} blocks over |t| {} (worst {:.2f} at block {}: {:.4f} +- {:.4f} "
                           "vs reference {:.4f} +- {:.4f}), total t {:.2f}, relative difference "
                           "of the totals {:+.4f}",
                           over, tested, k_t_block, worst_t, worst_block, worst_mean, worst_se,
                           worst_ref, worst_ref_se, total_t, relative_difference);
    }
};

/// `blocks` false: only the total is tested (for references whose blocks are heavy-tailed).
inline Agreement agreement(const SeedSet& a, const SeedSet& ref, bool blocks = true) {
    Agreement r;
    double peak = 0.0;
    for (double m : ref.block_mean) peak = std::max(peak, m);
    const double floor2 = (k_block_se_floor * peak) * (k_block_se_floor * peak);
    for (size_t i = 0; blocks && i < a.block_mean.size(); ++i) {
        const double va = a.block_variance(i) / a.count();
        const double vb = ref.block_variance(i) / ref.count() + floor2;
        if (a.block_mean[i] == 0.0 && ref.block_mean[i] == 0.0 && va == 0.0 && vb == 0.0)
            continue;  // background in every render
        ++r.tested;
        const double t = welch_t(a.block_mean[i], va, ref.block_mean[i], vb);
        if (std::abs(t) > r.worst_t) {
            r.worst_t = std::abs(t), r.worst_block = int(i);
            r.worst_mean = a.block_mean[i], r.worst_ref = ref.block_mean[i];
            r.worst_se = std::sqrt(va), r.worst_ref_se = std::sqrt(vb);
        }
        if (std::abs(t) > k_t_block) ++r.over;
    }
    r.total_t = welch_t(a.total_mean(), a.total_variance() / a.count(), ref.total_mean(),
                        ref.total_variance() / ref.count());
    r.relative_difference = a.total_mean() / ref.total_mean() - 1.0;
    return r;
}

/// Per-pixel mean squared error of one render of `a` against the expected reference image:
/// mean over renders, pixels and channels of (a - mean_ref)^2, minus the variance of mean_ref
/// (estimated from the reference's seeds), so that it estimates E[(a - E ref)^2] without bias.
/// `per_render` receives the uncorrected MSE of each render (for its spread).
inline double mse_against(const SeedSet& a, const SeedSet& ref,
                          std::vector<double>* per_render = nullptr) {
    double sum = 0.0;
    for (const auto& im : a.images) {
        double s = 0.0;
        for (size_t i = 0; i < im.size(); ++i) s += (im[i] - ref.mean[i]) * (im[i] - ref.mean[i]);
        s /= double(im.size());
        if (per_render) per_render->push_back(s);
        sum += s;
    }
    return sum / a.count() - ref.pixel_variance() / ref.count();
}

/// One accuracy scene loaded once at the references' resolution, rendered with any strategy,
/// sample count and seed (scene.options are changed between renders; load time is paid once).
class AccuracyScene {
public:
    explicit AccuracyScene(const std::string& name) : m_name(name) {
        m_reference = load_reference();
        SceneOverrides o;
        o.xres = m_reference.width, o.yres = m_reference.height;
        Diagnostics diag;
        diag.set_print(false);
        const std::string path = accuracy_dir() + "/" + name + ".rib";
        m_ok = load_scene(path, o, diag, m_scene) && m_reference.count() >= 2;
        EXPECT_TRUE(m_ok) << path << ": "
                          << (diag.all().empty() ? "no reference" : diag.all().front().str());
    }
    bool ok() const { return m_ok; }
    const SeedSet& reference() const { return m_reference; }

    Image render_one(const std::string& strategy, int samples, uint64_t seed) {
        m_scene.options.strategy = strategy;
        m_scene.options.light_samples_override = samples;
        m_scene.options.seed = seed;
        RenderSettings rs = settings;
        rs.threads = 2;
        return render(m_scene, rs);
    }
    /// What every render of this scene is given (threads are always 2).
    RenderSettings settings;
    /// Renders seeds 1..k.
    SeedSet render_seeds(const std::string& strategy, int samples, int k) {
        SeedSet s;
        for (int i = 0; i < k; ++i) s.add(render_one(strategy, samples, uint64_t(1 + i)));
        return s;
    }
    /// k renders that share the hider's pixel samples (Options::pixel_seed `hider_seed`,
    /// pixel_samples^2 per pixel) and differ only in the integrator's samples (Options::seed):
    /// their spread is the lighting estimator's alone, pixel-sample noise excluded.
    SeedSet render_lighting(const std::string& strategy, int samples, uint64_t hider_seed, int k,
                            int pixel_samples) {
        const int px = m_scene.options.pixel_samples_x, py = m_scene.options.pixel_samples_y;
        m_scene.options.pixel_samples_x = m_scene.options.pixel_samples_y = pixel_samples;
        m_scene.options.pixel_seed = hider_seed;
        SeedSet s;
        for (int i = 0; i < k; ++i)
            s.add(render_one(strategy, samples, hash_combine({hider_seed, uint64_t(i), 0x11ull})));
        m_scene.options.pixel_seed.reset();
        m_scene.options.pixel_samples_x = px, m_scene.options.pixel_samples_y = py;
        return s;
    }

private:
    SeedSet load_reference() const {
        SeedSet s;
        const nlohmann::json m = reference_manifest();
        if (!m.contains("scenes") || !m["scenes"].contains(m_name)) return s;
        for (const auto& file : m["scenes"][m_name]["images"]) {
            Image img;
            const auto err = read_image(accuracy_dir() + "/references/" +
                                            file.get<std::string>(), img);
            EXPECT_FALSE(err.has_value()) << *err;
            if (!err) s.add(img);
        }
        return s;
    }

    std::string m_name;
    Scene m_scene;
    SeedSet m_reference;
    bool m_ok = false;
};

}  // namespace tress::test
