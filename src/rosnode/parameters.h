// The node's ~private parameters onto NodeSettings: each setting whose flag was not on the command
// line takes the parameter's value when the parameter is set (names: node_config.h).
#pragma once
#include <ros/node_handle.h>

#include "rosnode/node_config.h"

namespace grasp::rosnode {

// `private_nh`: the node's private handle ("~"). Throws grasp::Error naming the parameter for a value
// of the wrong type.
void read_parameters(const ros::NodeHandle& private_nh, NodeSettings& settings);

}  // namespace grasp::rosnode
