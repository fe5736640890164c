// Image comparison metrics and pass/warn/fail decisions (see compare.h).
#include "reyes/compare.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "reyes/output.h"

namespace tress {

namespace {

/// Wraps an Image's pixels in an ImageBuf without copying. compare() only reads the buffer; the
/// const_cast is needed because ImageBuf's wrapping constructor takes a mutable pointer.
OIIO::ImageBuf wrap(const Image& image) {
    OIIO::ImageSpec spec(image.width, image.height, image.channel_count(), OIIO::TypeDesc::FLOAT);
    spec.channelnames = image.channels;
    return OIIO::ImageBuf(spec, const_cast<float*>(image.pixels.data()));
}

int64_t count_non_finite(const Image& image) {
    int64_t n = 0;
    for (float v : image.pixels) n += !std::isfinite(v);
    return n;
}

/// pbrt's relative MSE with B as the reference, summed in double over every value.
double relative_mse(const Image& a, const Image& b) {
    double sum = 0.0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const double d = double(a.pixels[i]) - double(b.pixels[i]);
        const double ref = b.pixels[i];
        sum += d * d / (ref * ref + 0.01);
    }
    return a.pixels.empty() ? 0.0 : sum / static_cast<double>(a.pixels.size());
}

/// Whether `value` of the metric is worse than `threshold` (PSNR: lower is worse).
bool exceeds(CompareMetric metric, double value, double threshold) {
    return metric == CompareMetric::psnr ? value < threshold : value > threshold;
}

std::string format_number(double v) {
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return fmt::format("{:.6g}", v);
}

}  // namespace

const char* metric_name(CompareMetric metric) {
    switch (metric) {
        case CompareMetric::max:
            return "max";
        case CompareMetric::rmse:
            return "rmse";
        case CompareMetric::relmse:
            return "relmse";
        case CompareMetric::psnr:
            return "psnr";
    }
    return "?";
}

const char* status_name(CompareStatus status) {
    switch (status) {
        case CompareStatus::pass:
            return "pass";
        case CompareStatus::warn:
            return "warn";
        case CompareStatus::fail:
            return "fail";
        case CompareStatus::size_mismatch:
            return "size_mismatch";
        case CompareStatus::read_error:
            return "read_error";
    }
    return "?";
}

std::optional<CompareMetric> parse_metric(const std::string& name) {
    for (CompareMetric m :
         {CompareMetric::max, CompareMetric::rmse, CompareMetric::relmse, CompareMetric::psnr})
        if (name == metric_name(m)) return m;
    return std::nullopt;
}

CompareResult compare_images(const Image& a, const Image& b, const CompareOptions& options) {
    CompareResult r;
    r.fail_threshold = options.fail;
    r.warn_threshold = options.warn.value_or(options.fail);
    r.warn_percent = options.warn_percent.value_or(options.fail_percent);
    if (a.width != b.width || a.height != b.height || a.channel_count() != b.channel_count()) {
        r.status = CompareStatus::size_mismatch;
        r.error =
            fmt::format("images differ in size: {}x{} with {} channels vs {}x{} with {}", a.width,
                        a.height, a.channel_count(), b.width, b.height, b.channel_count());
        return r;
    }
    r.width = a.width;
    r.height = a.height;
    r.channels = a.channel_count();
    const int64_t npixels = int64_t(a.width) * a.height;
    if (npixels == 0 || r.channels == 0) return r;  // nothing to differ

    // The per-pixel counts are always against absolute differences (as idiff); for the image
    // metrics the thresholds are judged below instead.
    const bool absolute = options.metric == CompareMetric::max;
    const float fail_abs = absolute ? float(r.fail_threshold) : std::numeric_limits<float>::max();
    const float warn_abs = absolute ? float(r.warn_threshold) : std::numeric_limits<float>::max();
    const OIIO::ImageBuf ia = wrap(a), ib = wrap(b);
    const OIIO::ImageBufAlgo::CompareResults cr =
        OIIO::ImageBufAlgo::compare(ia, ib, fail_abs, warn_abs);
    r.rmse = cr.rms_error;
    r.psnr = cr.PSNR;
    r.mean_error = cr.meanerror;
    r.max_error = cr.maxerror;
    r.max_x = cr.maxx;
    r.max_y = cr.maxy;
    r.max_channel = cr.maxc;
    r.max_channel_name = a.channels[static_cast<size_t>(cr.maxc)];
    r.relmse = relative_mse(a, b);
    if (absolute) {
        r.pixels_over_fail = static_cast<int64_t>(cr.nfail);
        r.pixels_over_warn = static_cast<int64_t>(cr.nwarn);
        r.percent_over_fail = 100.0 * double(r.pixels_over_fail) / double(npixels);
        r.percent_over_warn = 100.0 * double(r.pixels_over_warn) / double(npixels);
    }
    r.non_finite_a = count_non_finite(a);
    r.non_finite_b = count_non_finite(b);

    bool fail = false, warn = false;
    if (absolute) {
        fail = double(r.pixels_over_fail) > options.fail_percent / 100.0 * double(npixels);
        warn = double(r.pixels_over_warn) > r.warn_percent / 100.0 * double(npixels);
    } else {
        const double value = options.metric == CompareMetric::rmse     ? r.rmse
                             : options.metric == CompareMetric::relmse ? r.relmse
                                                                       : r.psnr;
        fail = exceeds(options.metric, value, r.fail_threshold);
        warn = exceeds(options.metric, value, r.warn_threshold);
    }
    if (r.non_finite_a > 0 || r.non_finite_b > 0) {
        fail = true;
        r.error = fmt::format("NaN/Inf values: {} in A, {} in B", r.non_finite_a, r.non_finite_b);
    }
    r.status = fail ? CompareStatus::fail : warn ? CompareStatus::warn : CompareStatus::pass;
    return r;
}

CompareResult compare_files(const std::string& a_path, const std::string& b_path,
                            const CompareOptions& options, Image* a_out, Image* b_out) {
    Image a, b;
    for (auto [path, image] : {std::pair{&a_path, &a}, std::pair{&b_path, &b}}) {
        if (auto err = read_image(*path, *image)) {
            CompareResult r;
            r.status = CompareStatus::read_error;
            r.error = *err;
            return r;
        }
    }
    CompareResult r = compare_images(a, b, options);
    if (a_out) *a_out = std::move(a);
    if (b_out) *b_out = std::move(b);
    return r;
}

Image difference_image(const Image& a, const Image& b) {
    Image diff;
    diff.allocate(a.width, a.height, a.channels);
    for (size_t i = 0; i < diff.pixels.size() && i < b.pixels.size(); ++i)
        diff.pixels[i] = std::abs(a.pixels[i] - b.pixels[i]);
    return diff;
}

nlohmann::json to_json(const CompareResult& r, const CompareOptions& options) {
    nlohmann::json j;
    j["status"] = status_name(r.status);
    j["exit_code"] = static_cast<int>(r.status);
    if (!r.error.empty()) j["error"] = r.error;
    if (r.status == CompareStatus::size_mismatch || r.status == CompareStatus::read_error) return j;
    j["width"] = r.width;
    j["height"] = r.height;
    j["channels"] = r.channels;
    j["metric"] = metric_name(options.metric);
    j["fail_threshold"] = r.fail_threshold;
    j["warn_threshold"] = r.warn_threshold;
    j["fail_percent"] = options.fail_percent;
    j["warn_percent"] = r.warn_percent;
    j["rmse"] = r.rmse;
    j["relmse"] = r.relmse;
    j["psnr"] = std::isfinite(r.psnr) ? nlohmann::json(r.psnr) : nlohmann::json(nullptr);
    j["mean_error"] = r.mean_error;
    j["max_error"] = r.max_error;
    j["max_location"] = {{"x", r.max_x},
                         {"y", r.max_y},
                         {"channel", r.max_channel},
                         {"channel_name", r.max_channel_name}};
    j["pixels_over_fail"] = r.pixels_over_fail;
    j["pixels_over_warn"] = r.pixels_over_warn;
    j["percent_over_fail"] = r.percent_over_fail;
    j["percent_over_warn"] = r.percent_over_warn;
    j["non_finite_a"] = r.non_finite_a;
    j["non_finite_b"] = r.non_finite_b;
    return j;
}

std::string format_report(const CompareResult& r, const CompareOptions& options) {
    if (r.status == CompareStatus::size_mismatch || r.status == CompareStatus::read_error)
        return fmt::format("{}: {}\n", status_name(r.status), r.error);
    std::string out;
    out += fmt::format("  size         {}x{}, {} channels\n", r.width, r.height, r.channels);
    out += fmt::format("  RMSE         {}\n", format_number(r.rmse));
    out += fmt::format("  relMSE       {}\n", format_number(r.relmse));
    out += fmt::format("  PSNR         {} dB\n", format_number(r.psnr));
    out += fmt::format("  mean error   {}\n", format_number(r.mean_error));
    out +=
        fmt::format("  max error    {} at ({}, {}) channel {} ({})\n", format_number(r.max_error),
                    r.max_x, r.max_y, r.max_channel, r.max_channel_name);
    if (options.metric == CompareMetric::max) {
        out += fmt::format("  over fail    {} pixels ({:.4g}%) > {}\n", r.pixels_over_fail,
                           r.percent_over_fail, format_number(r.fail_threshold));
        out += fmt::format("  over warn    {} pixels ({:.4g}%) > {}\n", r.pixels_over_warn,
                           r.percent_over_warn, format_number(r.warn_threshold));
    }
    if (!r.error.empty()) out += fmt::format("  {}\n", r.error);
    const char* verdict = r.status == CompareStatus::pass   ? "PASS"
                          : r.status == CompareStatus::warn ? "WARNING"
                                                            : "FAILURE";
    out += fmt::format("{} (metric {}, fail {}, warn {}", verdict, metric_name(options.metric),
                       format_number(r.fail_threshold), format_number(r.warn_threshold));
    if (options.metric == CompareMetric::max)
        out +=
            fmt::format(", failpercent {}%, warnpercent {}%", options.fail_percent, r.warn_percent);
    out += ")\n";
    return out;
}

}  // namespace tress
