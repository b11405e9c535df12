// The node as a nodelet (grasp/GraspNodelet, nodelet_plugins.xml): the same GraspNode on the manager's
// node handles, settings from the ~private parameters only, the planning worker on its own thread.
// Built into build/lib/libgrasp_nodelet.so (not into the grasp_rosnode library).
#include <memory>
#include <stdexcept>
#include <thread>

#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "rosnode/grasp_node.h"
#include "rosnode/parameters.h"

namespace grasp::rosnode {

class GraspNodelet : public nodelet::Nodelet {
 public:
  ~GraspNodelet() override {
    if (node_) node_->stop();
    if (worker_.joinable()) worker_.join();
  }

 private:
  void onInit() override {
    NodeSettings settings;
    NodeConfig config;
    try {
      read_parameters(getPrivateNodeHandle(), settings);
      config = make_config(settings, /*need_all=*/true);
    } catch (const std::exception& e) {
      NODELET_FATAL_STREAM("grasp nodelet: " << e.what());
      throw std::runtime_error(e.what());
    }
    node_ = std::make_unique<GraspNode>(std::move(config), getNodeHandle());
    worker_ = std::thread([this] { node_->run(); });
  }

  std::unique_ptr<GraspNode> node_;
  std::thread worker_;
};

}  // namespace grasp::rosnode

PLUGINLIB_EXPORT_CLASS(grasp::rosnode::GraspNodelet, nodelet::Nodelet)
