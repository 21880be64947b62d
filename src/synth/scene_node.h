#pragma once

// Internal: a scene written in place inside another YAML file (a suite's group), read with the
// scene file's rules; errors name `source` and the node's line there.
#include <string>

#include <yaml-cpp/yaml.h>

#include "pallet/synth/scene.h"

namespace pallet::internal {

// `directory` resolves the scene's relative paths (base, rig).
Scene ParseSceneNode(const YAML::Node& node, const std::string& source,
                     const std::string& directory);

}  // namespace pallet::internal
