#!/usr/bin/python3
"""Publishes one photo (and a pinhole camera_info) on camera/image_raw at ~rate Hz, new stamps each
time, so rviz under Xvfb has a live annotated image to show (test/tools/rviz_screenshot.sh)."""
import cv2
import rospy
from sensor_msgs.msg import CameraInfo, Image


def main():
    rospy.init_node("publish_photo")
    photo = cv2.imread(rospy.get_param("~image"), cv2.IMREAD_COLOR)
    if photo is None:
        rospy.logfatal("publish_photo: cannot read %s", rospy.get_param("~image"))
        raise SystemExit(1)
    images = rospy.Publisher("camera/image_raw", Image, queue_size=1)
    infos = rospy.Publisher("camera/camera_info", CameraInfo, queue_size=1)
    h, w = photo.shape[:2]
    f = w / 2 / 0.637  # 65 deg horizontal field of view
    rate = rospy.Rate(rospy.get_param("~rate", 2.0))
    while not rospy.is_shutdown():
        stamp = rospy.Time.now()
        info = CameraInfo(width=w, height=h, K=[f, 0, w / 2, 0, f, h / 2, 0, 0, 1])
        info.header.stamp, info.header.frame_id = stamp, "camera_optical_frame"
        infos.publish(info)
        msg = Image(height=h, width=w, encoding="bgr8", step=w * 3, data=photo.tobytes())
        msg.header = info.header
        images.publish(msg)
        rate.sleep()


if __name__ == "__main__":
    main()
