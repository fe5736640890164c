#include "reyes/cli.h"

#include "reyes/util/log.h"

#include <exception>
#include <new>

namespace tress::cli {

namespace {
std::string g_command_line;
}

const std::string& command_line() { return g_command_line; }

int run(int argc, char** argv) {
    for (int i = 0; i < argc; ++i) g_command_line += (i ? " " : "") + std::string(argv[i]);
    CLI::App app{"Tress: a REYES micropolygon renderer for hair", "tress"};
    app.set_version_flag("--version", std::string("tress ") + TRESS_VERSION);
    app.require_subcommand(1);
    int exit_code = 0;
    add_render_command(app, &exit_code);
    add_groom_command(app, &exit_code);
    add_bsdf_command(app, &exit_code);
    add_compare_command(app, &exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const std::bad_alloc&) {
        // Scene and I/O errors are reported where they happen; what reaches here is a failure of
        // the machine, reported instead of std::terminate's abort (no image has been written).
        log::error("out of memory");
        return 1;
    } catch (const std::exception& e) {
        log::error("{}", e.what());
        return 1;
    }
    return exit_code;
}

}  // namespace tress::cli
