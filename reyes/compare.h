// Image comparison for regression tests and accuracy-versus-time studies: the absolute metrics
// (RMSE, PSNR with peak 1, mean and maximum absolute difference and where it is, counts of pixels
// over thresholds) come from OpenImageIO's ImageBufAlgo::compare; the relative MSE is pbrt's,
// mean over every pixel and channel of (a - b)^2 / (b^2 + 0.01) with B the reference. Pass,
// warning and failure follow idiff's rules and exit codes (research/style_tests.md B.2). Pure
// functions of their inputs; safe to call from any thread.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>

#include "reyes/image.h"

namespace tress {

/// The metric that the fail/warn thresholds apply to.
enum class CompareMetric { max, rmse, relmse, psnr };

/// Outcome, numbered as idiff's exit codes.
enum class CompareStatus { pass = 0, warn = 1, fail = 2, size_mismatch = 3, read_error = 4 };

struct CompareOptions {
    CompareMetric metric = CompareMetric::max;
    /// Threshold on the metric. For max: a pixel fails when any channel differs by more than
    /// this; for rmse/relmse: the image fails when the metric exceeds it; for psnr (dB): the
    /// image fails when PSNR is below it. Default as idiff: any difference over 1e-6 fails.
    double fail = 1e-6;
    /// Warning threshold, same meaning; unset: equal to `fail` (no separate warning band).
    std::optional<double> warn;
    /// Max metric only: the image fails (warns) when more than this percentage of pixels
    /// exceeds the fail (warn) threshold. warn_percent unset: equal to fail_percent.
    double fail_percent = 0.0;
    std::optional<double> warn_percent;
};

struct CompareResult {
    CompareStatus status = CompareStatus::pass;
    /// Why the comparison could not be made (size mismatch, unreadable file), else empty.
    std::string error;
    int width = 0, height = 0, channels = 0;
    /// Over every pixel and channel: root mean square, pbrt's relative MSE, mean absolute
    /// difference, PSNR = 20 log10(1 / RMSE) in dB (+inf for identical images).
    double rmse = 0.0, relmse = 0.0, mean_error = 0.0, psnr = 0.0;
    /// Largest absolute difference and where: pixel (x, y), channel index and name.
    double max_error = 0.0;
    int max_x = 0, max_y = 0, max_channel = 0;
    std::string max_channel_name;
    /// Thresholds used (warn resolved) and pixels with any channel over each absolute threshold
    /// (the warn count includes failing pixels), with their percentages of all pixels.
    double fail_threshold = 0.0, warn_threshold = 0.0, warn_percent = 0.0;
    int64_t pixels_over_fail = 0, pixels_over_warn = 0;
    double percent_over_fail = 0.0, percent_over_warn = 0.0;
    /// NaN or infinite values in either image; any makes the comparison fail.
    int64_t non_finite_a = 0, non_finite_b = 0;
};

/// Compares `a` against the reference `b`. Different width, height or channel count gives
/// status size_mismatch with a message and no metrics.
CompareResult compare_images(const Image& a, const Image& b, const CompareOptions& options);

/// Reads both files (read_image) and compares them; an unreadable file gives read_error with the
/// reader's message naming it. When `a_out`/`b_out` are given they receive the images read.
CompareResult compare_files(const std::string& a_path, const std::string& b_path,
                            const CompareOptions& options, Image* a_out = nullptr,
                            Image* b_out = nullptr);

/// |a - b| per channel with a's channel names; the images must have equal sizes.
Image difference_image(const Image& a, const Image& b);

/// Name of a metric or status as printed and as accepted by --metric ("max", "rmse", ...).
const char* metric_name(CompareMetric metric);
const char* status_name(CompareStatus status);  ///< "pass", "warn", "fail", ...
std::optional<CompareMetric> parse_metric(const std::string& name);

/// The result as one JSON object (PSNR of identical images is null), and as a short table.
nlohmann::json to_json(const CompareResult& result, const CompareOptions& options);
std::string format_report(const CompareResult& result, const CompareOptions& options);

}  // namespace tress
