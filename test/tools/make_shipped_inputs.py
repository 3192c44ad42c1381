#!/usr/bin/python3
"""Inputs for the launch tests that run the shipped models: a few frames of the committed demo clip
(every 3rd frame of its first 4 m scene: none, pointing, thumbs up, stop) as an image folder, and the same frames as a rosbag of
camera/image_raw + camera/camera_info, the way a lab records one.

  make_shipped_inputs.py OUT_DIR     # writes OUT_DIR/frames/*.jpg and OUT_DIR/clip.bag
"""
import argparse
import os
import shutil

import cv2
import rosbag
import rospy
from sensor_msgs.msg import CameraInfo, Image

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEMO = os.path.join(ROOT, "test", "fixtures", "demo", "frames")
FRAMES = list(range(0, 36, 3))  # one scene at 4 m: none, pointing, thumbs up, stop
FX = 532.5694  # the demo clip's camera (test/fixtures/demo/labels.jsonl)


def camera_info(stamp, width, height):
    info = CameraInfo()
    info.header.stamp = stamp
    info.header.frame_id = "camera_optical_frame"
    info.width, info.height = width, height
    info.distortion_model = "plumb_bob"
    info.D = [0.0] * 5
    info.K = [FX, 0, width / 2.0, 0, FX, height / 2.0, 0, 0, 1]
    info.R = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    info.P = [FX, 0, width / 2.0, 0, 0, FX, height / 2.0, 0, 0, 0, 1, 0]
    return info


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir")
    parser.add_argument("--period", type=float, default=1.0, help="seconds between the bag's frames")
    args = parser.parse_args()
    frames_dir = os.path.join(args.out_dir, "frames")
    os.makedirs(frames_dir, exist_ok=True)
    with rosbag.Bag(os.path.join(args.out_dir, "clip.bag.tmp"), "w") as bag:
        for i, index in enumerate(FRAMES):
            name = "frame_%05d.jpg" % index
            shutil.copyfile(os.path.join(DEMO, name), os.path.join(frames_dir, name))
            bgr = cv2.imread(os.path.join(DEMO, name), cv2.IMREAD_COLOR)
            stamp = rospy.Time.from_sec(1000.0 + i * args.period)
            image = Image()
            image.header.stamp = stamp
            image.header.frame_id = "camera_optical_frame"
            image.height, image.width = bgr.shape[:2]
            image.encoding = "bgr8"
            image.step = image.width * 3
            image.data = bgr.tobytes()
            bag.write("/camera/camera_info", camera_info(stamp, image.width, image.height), stamp)
            bag.write("/camera/image_raw", image, stamp)
    os.replace(os.path.join(args.out_dir, "clip.bag.tmp"), os.path.join(args.out_dir, "clip.bag"))
    print("make_shipped_inputs: %d frames in %s and %s" % (len(FRAMES), frames_dir, os.path.join(args.out_dir, "clip.bag")))


if __name__ == "__main__":
    main()
