#include "build_info.h"

#include "git_commit.h"  // generated at every build: DEM_GIT_COMMIT
#ifndef DEM_BUILD_FLAGS
#define DEM_BUILD_FLAGS "unknown"
#endif
#ifndef DEM_COMPILER
#define DEM_COMPILER "unknown"
#endif

namespace dem {

std::string gitCommit() { return DEM_GIT_COMMIT; }
std::string buildFlags() { return DEM_BUILD_FLAGS; }
std::string buildDescription() { return gitCommit() + " " + DEM_COMPILER + " " + buildFlags(); }

}  // namespace dem
