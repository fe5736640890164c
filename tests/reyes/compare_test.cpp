// Tests of image comparison (reyes/compare.*, reyes/cli_compare.cpp): metrics on synthetic images
// with answers worked out by hand, every idiff exit code through the CLI subcommand, size
// mismatches, unreadable files, the difference image and the JSON report.
#include "reyes/compare.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "reyes/cli.h"
#include "reyes/output.h"

namespace tress {
namespace {

namespace fs = std::filesystem;

/// A: every value 0.5. B: A with (0, 1) R = 0.6 and (1, 1) B = 0.9 (a 2x2 RGB pair).
struct Pair {
    Image a, b;
    Pair() {
        a.allocate(2, 2, {"R", "G", "B"});
        for (float& v : a.pixels) v = 0.5f;
        b = a;
        b.at(0, 1, 0) = 0.6f;
        b.at(1, 1, 2) = 0.9f;
    }
};

// Hand-worked answers for Pair (12 values, two differences 0.1 and 0.4).
const double k_sum_sq = 0.1 * 0.1 + 0.4 * 0.4;
const double k_rmse = std::sqrt(k_sum_sq / 12.0);
const double k_relmse = (0.01 / (0.36 + 0.01) + 0.16 / (0.81 + 0.01)) / 12.0;
const double k_psnr = 20.0 * std::log10(1.0 / k_rmse);

TEST(Compare, MetricsMatchHandWorkedAnswers) {
    const Pair p;
    const CompareResult r = compare_images(p.a, p.b, {});
    EXPECT_EQ(r.status, CompareStatus::fail);  // default: any difference over 1e-6 fails
    EXPECT_NEAR(r.rmse, k_rmse, 1e-6);
    EXPECT_NEAR(r.relmse, k_relmse, 1e-7);
    EXPECT_NEAR(r.psnr, k_psnr, 1e-4);
    EXPECT_NEAR(r.mean_error, 0.5 / 12.0, 1e-7);
    EXPECT_NEAR(r.max_error, 0.4, 1e-6);
    EXPECT_EQ(r.max_x, 1);
    EXPECT_EQ(r.max_y, 1);
    EXPECT_EQ(r.max_channel, 2);
    EXPECT_EQ(r.max_channel_name, "B");
    EXPECT_EQ(r.pixels_over_fail, 2);
    EXPECT_DOUBLE_EQ(r.percent_over_fail, 50.0);
}

TEST(Compare, RelativeMseUsesBAsTheReference) {
    const Pair p;
    const CompareResult swapped = compare_images(p.b, p.a, {});
    EXPECT_NEAR(swapped.relmse, (0.01 + 0.16) / (0.25 + 0.01) / 12.0, 1e-7);
    EXPECT_NEAR(swapped.rmse, k_rmse, 1e-6);  // symmetric
}

TEST(Compare, PixelsAreCountedOncePerPixelNotPerChannel) {
    Image a, b;
    a.allocate(3, 1, {"R", "G", "B"});
    b = a;
    for (int c = 0; c < 3; ++c) b.at(0, 0, c) = 1.0f;  // one pixel, three failing channels
    CompareOptions options;
    options.fail = 0.5;
    const CompareResult r = compare_images(a, b, options);
    EXPECT_EQ(r.pixels_over_fail, 1);
    EXPECT_NEAR(r.percent_over_fail, 100.0 / 3.0, 1e-9);
}

TEST(Compare, IdenticalImagesPassWithInfinitePsnrAndNullInJson) {
    const Pair p;
    const CompareResult r = compare_images(p.a, p.a, {});
    EXPECT_EQ(r.status, CompareStatus::pass);
    EXPECT_EQ(r.rmse, 0.0);
    EXPECT_EQ(r.max_error, 0.0);
    EXPECT_TRUE(std::isinf(r.psnr));
    const nlohmann::json j = to_json(r, {});
    EXPECT_TRUE(j["psnr"].is_null());
    EXPECT_EQ(j["status"], "pass");
}

TEST(Compare, ThresholdsOnEachMetric) {
    const Pair p;
    const auto status = [&](CompareMetric metric, double fail, std::optional<double> warn,
                            double fail_percent = 0.0) {
        CompareOptions o;
        o.metric = metric;
        o.fail = fail;
        o.warn = warn;
        o.fail_percent = fail_percent;
        return compare_images(p.a, p.b, o).status;
    };
    using M = CompareMetric;
    using S = CompareStatus;
    EXPECT_EQ(status(M::max, 0.5, std::nullopt), S::pass);
    EXPECT_EQ(status(M::max, 0.5, 0.05), S::warn);
    EXPECT_EQ(status(M::max, 0.2, std::nullopt), S::fail);         // one pixel of four over 0.2
    EXPECT_EQ(status(M::max, 0.2, std::nullopt, 25.0), S::pass);   // 25% allowed (not more)
    EXPECT_EQ(status(M::max, 0.05, std::nullopt, 25.0), S::fail);  // two pixels: 50%
    EXPECT_EQ(status(M::rmse, k_rmse * 1.01, std::nullopt), S::pass);
    EXPECT_EQ(status(M::rmse, k_rmse * 0.99, std::nullopt), S::fail);
    EXPECT_EQ(status(M::rmse, k_rmse * 1.01, k_rmse * 0.99), S::warn);
    EXPECT_EQ(status(M::relmse, k_relmse * 1.01, std::nullopt), S::pass);
    EXPECT_EQ(status(M::relmse, k_relmse * 0.99, std::nullopt), S::fail);
    EXPECT_EQ(status(M::psnr, k_psnr - 0.1, std::nullopt), S::pass);  // PSNR: lower is worse
    EXPECT_EQ(status(M::psnr, k_psnr + 0.1, std::nullopt), S::fail);
    EXPECT_EQ(status(M::psnr, k_psnr - 0.1, k_psnr + 0.1), S::warn);
}

TEST(Compare, SizeAndChannelMismatch) {
    const Pair p;
    Image small;
    small.allocate(2, 1, {"R", "G", "B"});
    CompareResult r = compare_images(p.a, small, {});
    EXPECT_EQ(r.status, CompareStatus::size_mismatch);
    EXPECT_EQ(r.error, "images differ in size: 2x2 with 3 channels vs 2x1 with 3");
    Image grey;
    grey.allocate(2, 2, {"Y"});
    EXPECT_EQ(compare_images(p.a, grey, {}).status, CompareStatus::size_mismatch);
}

TEST(Compare, NonFiniteValuesFail) {
    Pair p;
    p.a.at(0, 0, 1) = std::numeric_limits<float>::quiet_NaN();
    p.b = p.a;
    p.b.at(0, 0, 1) = 0.5f;
    CompareOptions o;
    o.fail = 1.0;
    const CompareResult r = compare_images(p.a, p.b, o);
    EXPECT_EQ(r.status, CompareStatus::fail);
    EXPECT_EQ(r.non_finite_a, 1);
    EXPECT_EQ(r.non_finite_b, 0);
    EXPECT_NE(r.error.find("NaN/Inf values: 1 in A, 0 in B"), std::string::npos);
}

/// Runs `tress compare ...` through the CLI subcommand, capturing stdout.
struct CliRun {
    int code = -1;
    std::string out;
};
CliRun run_compare(std::vector<std::string> args) {
    CLI::App app{"test"};
    int code = -1;
    cli::add_compare_command(app, &code);
    args.insert(args.begin(), "compare");
    std::vector<std::string> reversed(args.rbegin(), args.rend());
    testing::internal::CaptureStdout();
    app.parse(reversed);
    CliRun run;
    run.out = testing::internal::GetCapturedStdout();
    run.code = code;
    return run;
}

class CompareCli : public ::testing::Test {
  protected:
    void SetUp() override {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        m_dir = fs::temp_directory_path() /
                fmt::format("tress_compare_test_{}_{}", getpid(), info->name());
        fs::create_directories(m_dir);
        const Pair p;
        ASSERT_EQ(write_image(p.a, file("a.exr"), {}), std::nullopt);
        ASSERT_EQ(write_image(p.b, file("b.exr"), {}), std::nullopt);
        Image wide;
        wide.allocate(3, 2, {"R", "G", "B"});
        ASSERT_EQ(write_image(wide, file("wide.exr"), {}), std::nullopt);
    }
    void TearDown() override { fs::remove_all(m_dir); }
    std::string file(const std::string& name) const { return (m_dir / name).string(); }
    fs::path m_dir;
};

TEST_F(CompareCli, ExitCodesFollowIdiff) {
    EXPECT_EQ(run_compare({file("a.exr"), file("a.exr")}).code, 0);
    EXPECT_EQ(run_compare({file("a.exr"), file("b.exr"), "--fail", "0.5", "--warn", "0.05"}).code,
              1);
    EXPECT_EQ(run_compare({file("a.exr"), file("b.exr"), "--fail", "0.2"}).code, 2);
    EXPECT_EQ(
        run_compare({file("a.exr"), file("b.exr"), "--fail", "0.2", "--failpercent", "25"}).code,
        0);
    EXPECT_EQ(run_compare({file("a.exr"), file("b.exr"), "--metric", "rmse", "--fail", "0.1"}).code,
              2);
    EXPECT_EQ(run_compare({file("a.exr"), file("b.exr"), "--metric", "psnr", "--fail", "15"}).code,
              0);
    EXPECT_EQ(run_compare({file("a.exr"), file("wide.exr")}).code, 3);
    EXPECT_EQ(run_compare({file("a.exr"), file("missing.exr")}).code, 4);
}

TEST_F(CompareCli, TextReportNamesTheNumbers) {
    const CliRun run = run_compare({file("a.exr"), file("b.exr"), "--fail", "0.2"});
    EXPECT_NE(run.out.find("max error    0.4 at (1, 1) channel 2 (B)"), std::string::npos)
        << run.out;
    EXPECT_NE(run.out.find("over fail    1 pixels (25%) > 0.2"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("FAILURE (metric max, fail 0.2"), std::string::npos) << run.out;
}

TEST_F(CompareCli, JsonReportAndDiffImage) {
    const std::string diff = file("diff.exr");
    const CliRun run =
        run_compare({file("a.exr"), file("b.exr"), "--json", "--diff", diff, "--fail", "0.5"});
    EXPECT_EQ(run.code, 0);
    const nlohmann::json j = nlohmann::json::parse(run.out);
    EXPECT_EQ(j["status"], "pass");
    EXPECT_NEAR(j["rmse"].get<double>(), k_rmse, 1e-6);
    EXPECT_NEAR(j["relmse"].get<double>(), k_relmse, 1e-7);
    EXPECT_NEAR(j["psnr"].get<double>(), k_psnr, 1e-4);
    EXPECT_EQ(j["max_location"]["x"], 1);
    EXPECT_EQ(j["max_location"]["channel_name"], "B");
    EXPECT_EQ(j["pixels_over_fail"], 0);

    Image d;
    ASSERT_EQ(read_image(diff, d), std::nullopt);
    const Pair p;
    ASSERT_EQ(d.pixels.size(), p.a.pixels.size());
    for (size_t i = 0; i < d.pixels.size(); ++i)
        EXPECT_FLOAT_EQ(d.pixels[i], std::abs(p.a.pixels[i] - p.b.pixels[i])) << i;
}

TEST_F(CompareCli, UnreadableFileIsNamedInJson) {
    std::ofstream(file("junk.exr")) << "not an image";
    const CliRun run = run_compare({file("junk.exr"), file("a.exr"), "--json"});
    EXPECT_EQ(run.code, 4);
    const nlohmann::json j = nlohmann::json::parse(run.out);
    EXPECT_EQ(j["status"], "read_error");
    EXPECT_NE(j["error"].get<std::string>().find("cannot read '" + file("junk.exr") + "'"),
              std::string::npos);
}

TEST_F(CompareCli, BadMetricIsAParseError) {
    CLI::App app{"test"};
    int code = -1;
    cli::add_compare_command(app, &code);
    EXPECT_THROW(app.parse(std::vector<std::string>{"mse", "--metric", file("b.exr"), file("a.exr"),
                                                    "compare"}),
                 CLI::ValidationError);
}

}  // namespace
}  // namespace tress
