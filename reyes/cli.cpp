#include "reyes/cli.h"

#include "reyes/util/log.h"

namespace tress::cli {

int run(int argc, char** argv) {
    CLI::App app{"Tress: a REYES micropolygon renderer for hair", "tress"};
    app.set_version_flag("--version", std::string("tress ") + TRESS_VERSION);
    app.require_subcommand(1);
    int exit_code = 0;
    add_render_command(app, &exit_code);
    add_groom_command(app, &exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    }
    return exit_code;
}

}  // namespace tress::cli
