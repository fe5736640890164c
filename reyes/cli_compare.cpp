// `tress compare A B`: compares an image against a reference with idiff's thresholds and exit
// codes (0 pass, 1 warning, 2 failure, 3 size mismatch, 4 unreadable file); the metrics and the
// decision rules are in reyes/compare.h.
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "reyes/cli.h"
#include "reyes/compare.h"
#include "reyes/output.h"
#include "reyes/util/log.h"

namespace tress::cli {

namespace {

struct CompareArgs {
    std::string a, b, diff, metric = "max";
    double fail = 1e-6, fail_percent = 0.0;
    std::optional<double> warn, warn_percent;
    bool json = false;
};

int run_compare(const CompareArgs& args) {
    CompareOptions options;
    options.metric = *parse_metric(args.metric);  // CLI11 has checked the name
    options.fail = args.fail;
    options.warn = args.warn;
    options.fail_percent = args.fail_percent;
    options.warn_percent = args.warn_percent;

    Image a, b;
    CompareResult result = compare_files(args.a, args.b, options, &a, &b);
    const bool compared =
        result.status != CompareStatus::read_error && result.status != CompareStatus::size_mismatch;
    if (compared && !args.diff.empty()) {
        if (auto err = write_image(difference_image(a, b), args.diff, {})) {
            log::error("{}", *err);
            result.status = CompareStatus::read_error;  // idiff's "file error" code
            result.error = *err;
        }
    }
    if (args.json) {
        nlohmann::json j = to_json(result, options);
        j["a"] = args.a;
        j["b"] = args.b;
        if (!args.diff.empty()) j["diff"] = args.diff;
        std::fputs((j.dump(2) + "\n").c_str(), stdout);
    } else {
        if (!compared) log::error("{}", result.error);
        std::fputs(fmt::format("{} vs {} (reference)\n", args.a, args.b).c_str(), stdout);
        std::fputs(format_report(result, options).c_str(), stdout);
    }
    return static_cast<int>(result.status);
}

}  // namespace

void add_compare_command(CLI::App& app, int* exit_code) {
    auto args = std::make_shared<CompareArgs>();
    CLI::App* cmd =
        app.add_subcommand("compare",
                           "Compare an image with a reference (exit 0 pass, 1 warn, 2 fail, 3 size "
                           "mismatch, 4 file error)");
    cmd->add_option("a", args->a, "Image to test")->required();
    cmd->add_option("b", args->b, "Reference image")->required();
    cmd->add_option("--fail", args->fail,
                    "Failure threshold on the metric (max: per channel value; psnr: dB below "
                    "which it fails)")
        ->capture_default_str();
    cmd->add_option("--failpercent", args->fail_percent,
                    "Max metric: percentage of pixels allowed over --fail")
        ->check(CLI::Range(0.0, 100.0))
        ->capture_default_str();
    cmd->add_option("--warn", args->warn, "Warning threshold (default: the failure threshold)");
    cmd->add_option("--warnpercent", args->warn_percent,
                    "Max metric: percentage of pixels allowed over --warn (default: "
                    "--failpercent)")
        ->check(CLI::Range(0.0, 100.0));
    cmd->add_option("--metric", args->metric, "Metric the thresholds apply to")
        ->check(CLI::IsMember({"max", "rmse", "relmse", "psnr"}))
        ->capture_default_str();
    cmd->add_option("--diff", args->diff, "Write |A - B| to this file (EXR recommended)");
    cmd->add_flag("--json", args->json, "Print the results as one JSON object");
    cmd->callback([args, exit_code] { *exit_code = run_compare(*args); });
}

}  // namespace tress::cli
