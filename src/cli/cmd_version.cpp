// `grasp version`: prints the version and the build configuration.
#include <cstdio>

#include "cli/command.h"

namespace {
const bool registered = grasp::cli::register_command(
    {"version", "Print the version and build configuration", [](CLI::App&) {
       return [] {
         std::printf("grasp %s (C++%ld, %s)\n", GRASP_VERSION, __cplusplus / 100 % 100 + 0L,
#ifdef NDEBUG
                     "release"
#else
                     "debug"
#endif
         );
         return 0;
       };
     }});
}  // namespace
