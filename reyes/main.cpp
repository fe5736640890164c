// Entry point of the `tress` command; everything is in reyes/cli*.cpp.
#include "reyes/cli.h"

int main(int argc, char** argv) { return tress::cli::run(argc, argv); }
