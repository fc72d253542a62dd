// Small helpers shared by the core tests: scenes written inline as YAML.
#pragma once

#include <Eigen/Geometry>
#include <string>

#include "mass_spring_sim/core/scene.h"
#include "mass_spring_sim/core/world.h"

namespace mass_spring_sim {
namespace test {

inline Model model_from_yaml(const std::string& yaml) {
  return build_model(parse_scene(yaml, "inline.yaml"));
}

// The message of the SceneError that `yaml` raises, or "" if it loads.
inline std::string scene_error(const std::string& yaml) {
  try {
    model_from_yaml(yaml);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}

inline std::string source_path(const std::string& relative) {
  return std::string(MSS_SOURCE_DIR) + "/" + relative;
}

}  // namespace test
}  // namespace mass_spring_sim
