// Finding the package's own helper scripts at run time. Installed, catkin_install_python puts them
// beside the executables (lib/urgr); in a build tree they stay in the source's scripts/.
#pragma once

#include <string>

namespace urgr {

/// `name` beside the running executable when it is there, else `fallback_dir`/`name`.
std::string packageScript(const std::string& name, const std::string& fallback_dir);

}  // namespace urgr
