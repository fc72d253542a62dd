#include "file_access.h"

#include <algorithm>
#include <system_error>
#include <utility>

namespace mass_spring_sim {
namespace ros_layer {

namespace fs = std::filesystem;

namespace {

std::string quoted(const std::string& s) { return "'" + s + "'"; }

}  // namespace

AllowedDirectories::AllowedDirectories(std::string parameter) : parameter_(std::move(parameter)) {}

Status AllowedDirectories::add(const std::string& dir, const std::string& key) {
  if (dir.empty()) return Status::error(key + ": empty directory name");
  std::error_code ec;
  const fs::path canonical = fs::canonical(fs::path(dir), ec);
  if (ec) return Status::error(key + ": " + quoted(dir) + ": " + ec.message());
  if (!fs::is_directory(canonical, ec))
    return Status::error(key + ": " + quoted(dir) + " is not a directory");
  if (std::find(dirs_.begin(), dirs_.end(), canonical) == dirs_.end()) dirs_.push_back(canonical);
  return Status::success();
}

Status AllowedDirectories::resolve(const std::string& path, fs::path* canonical) const {
  if (path.empty()) return Status::error("path: empty");
  // A NUL would cut the name the OS sees short of the one checked here.
  if (path.find('\0') != std::string::npos)
    return Status::error("path: contains a NUL character");
  std::error_code ec;
  // weakly_canonical: the existing prefix resolved through every symlink, the rest folded
  // lexically ('..' included). Relative paths are taken from the working directory.
  const fs::path absolute = fs::absolute(fs::path(path), ec);
  if (!ec) *canonical = fs::weakly_canonical(absolute, ec);
  if (ec) return Status::error("path: " + quoted(path) + ": " + ec.message());
  if (!contains(*canonical)) {
    return Status::error("path: " + quoted(path) + " resolves to " + quoted(canonical->string()) +
                         ", outside the allowed directories " + describe() + " (" + parameter_ +
                         ")");
  }
  return Status::success();
}

bool AllowedDirectories::contains(const fs::path& canonical) const {
  for (const fs::path& dir : dirs_) {
    // Component-wise prefix: "/a/b" contains "/a/b/c" but not "/a/bc".
    auto d = dir.begin();
    auto p = canonical.begin();
    for (; d != dir.end() && p != canonical.end() && *d == *p; ++d, ++p) {
    }
    if (d == dir.end()) return true;
  }
  return false;
}

Status AllowedDirectories::check_read(const std::string& path, std::uintmax_t max_bytes,
                                      const std::string& size_parameter,
                                      std::string* canonical) const {
  fs::path resolved;
  if (Status st = resolve(path, &resolved); !st) return st;
  std::error_code ec;
  const fs::file_status status = fs::status(resolved, ec);
  if (!fs::exists(status)) return Status::error("path: " + quoted(path) + ": no such file");
  if (!fs::is_regular_file(status))
    return Status::error("path: " + quoted(path) + ": not a regular file");
  const std::uintmax_t bytes = fs::file_size(resolved, ec);
  if (ec) return Status::error("path: " + quoted(path) + ": " + ec.message());
  if (bytes > max_bytes) {
    return Status::error("path: " + quoted(path) + ": " + std::to_string(bytes) +
                         " bytes, limit " + std::to_string(max_bytes) + " bytes (" +
                         size_parameter + ")");
  }
  *canonical = resolved.string();
  return Status::success();
}

Status AllowedDirectories::check_write(const std::string& path, std::string* canonical) const {
  fs::path resolved;
  if (Status st = resolve(path, &resolved); !st) return st;
  std::error_code ec;
  const fs::file_status status = fs::status(resolved, ec);
  if (fs::exists(status) && !fs::is_regular_file(status))
    return Status::error("path: " + quoted(path) + ": exists and is not a regular file");
  if (!fs::is_directory(resolved.parent_path(), ec))
    return Status::error("path: " + quoted(path) + ": no such directory " +
                         quoted(resolved.parent_path().string()));
  *canonical = resolved.string();
  return Status::success();
}

std::string AllowedDirectories::describe() const {
  std::string out = "[";
  for (std::size_t k = 0; k < dirs_.size(); ++k) out += (k ? ", " : "") + dirs_[k].string();
  return out + "]";
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
