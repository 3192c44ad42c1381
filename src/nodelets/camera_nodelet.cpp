// camera_node as a nodelet: frames go to a recognizer nodelet in the same manager without a copy.
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "urgr_ros/camera_ros.hpp"

namespace urgr_ros {

class CameraNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    try {
      camera_ = std::make_unique<urgr_ros::CameraRos>(getNodeHandle(), getPrivateNodeHandle());
      // A nodelet cannot exit on its own: at the end of a file or folder source the manager ends, and
      // the recognizer nodelet with it (camera_node alone exits; docs/PARAMETERS.md).
      bool exit_at_end = true;
      getPrivateNodeHandle().param("exit_at_end", exit_at_end, true);
      if (exit_at_end) camera_->setOnEnd([] { ros::shutdown(); });
    } catch (const std::exception& e) {
      NODELET_FATAL("%s", e.what());
      throw;
    }
  }
  std::unique_ptr<urgr_ros::CameraRos> camera_;
};

}  // namespace urgr_ros

PLUGINLIB_EXPORT_CLASS(urgr_ros::CameraNodelet, nodelet::Nodelet)
