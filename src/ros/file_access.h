// Which files a request may name. ROS 1 has no authentication: anyone who reaches the master can
// call ~load_scene (or any other service that takes a path), so a path in a request is untrusted.
// The node reads (or writes) only files inside the directories it was configured with at start
// (parameters are read once, so setting them later widens nothing).
//
// A path is checked after it is made canonical: relative to the working directory, `.` and `..`
// folded and every symlink resolved (std::filesystem::weakly_canonical), so neither `..` nor a
// link inside an allowed directory reaches a file outside it. The canonical path is what the
// caller then opens. A directory contains a path when its canonical components are a prefix of
// the path's, component by component: /data/scenes does not contain /data/scenes2/x.yaml.
//
// Left open: a file swapped for a symlink between the check and the open (a race with someone
// who can already write into an allowed directory).
//
// No ROS here (std::filesystem only), so that the check is tested without a master.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mass_spring_sim/core/checks.h"

namespace mass_spring_sim {
namespace ros_layer {

class AllowedDirectories {
 public:
  // `parameter` names the setting in messages, e.g. "~scene_dirs".
  explicit AllowedDirectories(std::string parameter = "~scene_dirs");

  // Adds a directory, canonical from now on. Fails (naming `key` and the path) when it is not an
  // existing directory: a typo must not silently allow nothing, or something else later.
  Status add(const std::string& dir, const std::string& key);

  // For reading: `path` must resolve to an existing regular file (not a directory, device or
  // FIFO, which would block the reader) inside one of the directories, of at most `max_bytes`
  // (`size_parameter` names that limit in the message). On success *canonical is the resolved
  // path to open. Each error names the path; one outside every directory also names the
  // resolved path and the directories.
  Status check_read(const std::string& path, std::uintmax_t max_bytes,
                    const std::string& size_parameter, std::string* canonical) const;
  // For writing: `path` must resolve inside one of the directories, its parent directory must
  // exist, and an existing file must be a regular file (it is then overwritten).
  Status check_write(const std::string& path, std::string* canonical) const;

  // "[/a/config, /b/scenes]"
  std::string describe() const;
  const std::vector<std::filesystem::path>& directories() const { return dirs_; }

 private:
  // Canonical form of `path`, or an error naming it.
  Status resolve(const std::string& path, std::filesystem::path* canonical) const;
  bool contains(const std::filesystem::path& canonical) const;

  std::string parameter_;
  std::vector<std::filesystem::path> dirs_;  // canonical, no duplicates
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
