#include "urgr/common/package_files.hpp"

#include <filesystem>
#include <system_error>

namespace urgr {

std::string packageScript(const std::string& name, const std::string& fallback_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path beside = exe.parent_path() / name;
    if (fs::is_regular_file(beside, ec)) return beside.string();
  }
  return (fs::path(fallback_dir) / name).string();
}

}  // namespace urgr
