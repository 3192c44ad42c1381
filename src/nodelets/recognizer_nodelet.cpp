// urgr_node as a nodelet, so a camera nodelet in the same manager hands it frames without a copy.
#include <nodelet/nodelet.h>
#include <pluginlib/class_list_macros.hpp>

#include "urgr_ros/recognizer_ros.hpp"

namespace urgr_ros {

class RecognizerNodelet : public nodelet::Nodelet {
 private:
  void onInit() override {
    try {
      recognizer_ = std::make_unique<urgr_ros::RecognizerRos>(getNodeHandle(), getPrivateNodeHandle());
    } catch (const std::exception& e) {
      NODELET_FATAL("%s", e.what());
      throw;
    }
  }
  std::unique_ptr<urgr_ros::RecognizerRos> recognizer_;
};

}  // namespace urgr_ros

PLUGINLIB_EXPORT_CLASS(urgr_ros::RecognizerNodelet, nodelet::Nodelet)
