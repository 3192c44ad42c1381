#!/usr/bin/python3
"""markers_node: what rviz shows besides the image (urgr/markers, visualization_msgs/MarkerArray):
  - the user's estimated 3-D position (urgr/user_position) as a sphere with its distance written above,
  - the behaviour state (behavior/state) as text over the robot,
  - the commanded velocity (cmd_vel) as an arrow from the robot,
  - the user's body keypoints (urgr/skeleton) as a stick figure standing at the user's position: each
    keypoint's camera ray (camera/camera_info) cut at the user's depth, so the figure is as tall as the
    user and lies in the camera's optical frame (keypoints below ~skeleton_min_confidence are left out).
Markers expire (~lifetime) so a silent topic makes its marker vanish instead of showing stale data.
Optionally (~camera_mount = [x, y, z] metres in ~robot_frame) publishes the static transform
robot_frame -> camera frame (optical: z forward, x right, y down), so the user's position, given in
the camera's optical frame, is drawn where it is relative to the robot. See docs/PARAMETERS.md."""
import math

import rospy
import tf2_ros
from geometry_msgs.msg import Point, PointStamped, TransformStamped, Twist
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from sensor_msgs.msg import CameraInfo
from urgr.msg import BehaviorState, Skeleton2D

USER_ID, USER_TEXT_ID, STATE_ID, VELOCITY_ID, BONES_ID, JOINTS_ID = range(6)

# Bones of the 18-point skeleton, by urgr/Skeleton2D's constants (ROS4HRI's order).
S = Skeleton2D
BONES = [(S.NOSE, S.NECK), (S.NECK, S.RIGHT_SHOULDER), (S.RIGHT_SHOULDER, S.RIGHT_ELBOW),
         (S.RIGHT_ELBOW, S.RIGHT_WRIST), (S.NECK, S.LEFT_SHOULDER), (S.LEFT_SHOULDER, S.LEFT_ELBOW),
         (S.LEFT_ELBOW, S.LEFT_WRIST), (S.RIGHT_SHOULDER, S.RIGHT_HIP), (S.LEFT_SHOULDER, S.LEFT_HIP),
         (S.RIGHT_HIP, S.LEFT_HIP), (S.RIGHT_HIP, S.RIGHT_KNEE), (S.RIGHT_KNEE, S.RIGHT_ANKLE),
         (S.LEFT_HIP, S.LEFT_KNEE), (S.LEFT_KNEE, S.LEFT_ANKLE), (S.NOSE, S.LEFT_EYE), (S.NOSE, S.RIGHT_EYE),
         (S.LEFT_EYE, S.LEFT_EAR), (S.RIGHT_EYE, S.RIGHT_EAR)]
WRISTS = (S.LEFT_WRIST, S.RIGHT_WRIST)
# A skeleton and the user position of the same frame arrive on two topics in either order.
PENDING_FRAMES = 10


def skeleton_points(skeleton, info, depth, min_confidence):
    """Keypoint index -> geometry_msgs/Point in the camera's optical frame: the keypoint's ray through
    the pinhole camera of `info`, at z = depth metres. Keypoints without a finite position or under
    min_confidence are left out."""
    fx, fy, cx, cy = info.K[0], info.K[4], info.K[2], info.K[5]
    if not (fx > 0 and fy > 0 and info.width > 0 and info.height > 0 and math.isfinite(depth) and depth > 0):
        return {}
    points = {}
    for index, p in enumerate(skeleton.skeleton):
        if not (math.isfinite(p.x) and math.isfinite(p.y) and math.isfinite(p.c)) or p.c < min_confidence:
            continue
        u, v = p.x * info.width, p.y * info.height
        points[index] = Point(x=(u - cx) / fx * depth, y=(v - cy) / fy * depth, z=depth)
    return points


def colour(r, g, b, a=1.0):
    return ColorRGBA(r=r, g=g, b=b, a=a)


class MarkersNode:
    def __init__(self):
        self.robot_frame = rospy.get_param("~robot_frame", "base_link")
        self.lifetime = float(rospy.get_param("~lifetime", 1.0))
        self.arrow_scale = float(rospy.get_param("~arrow_scale", 1.0))
        self.skeleton_min_confidence = float(rospy.get_param("~skeleton_min_confidence", 0.3))
        if not 0 <= self.skeleton_min_confidence <= 1:
            raise ValueError("parameter ~skeleton_min_confidence must be in [0, 1], got %s" %
                             self.skeleton_min_confidence)
        if not 0 < self.lifetime <= 60:
            raise ValueError("parameter ~lifetime must be in (0, 60] s, got %s" % self.lifetime)
        if not 0 < self.arrow_scale <= 100:
            raise ValueError("parameter ~arrow_scale must be in (0, 100], got %s" % self.arrow_scale)
        self.pub = rospy.Publisher("urgr/markers", MarkerArray, queue_size=10)
        mount = rospy.get_param("~camera_mount", [])
        if mount:
            self.publish_camera_mount(mount, rospy.get_param("~camera_frame", "camera_optical_frame"))
        rospy.Subscriber("urgr/user_position", PointStamped, self.on_user, queue_size=5)
        rospy.Subscriber("behavior/state", BehaviorState, self.on_state, queue_size=5)
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd_vel, queue_size=5)
        self.camera_info = None
        self.pending_skeletons, self.pending_depths = {}, {}
        rospy.Subscriber("camera/camera_info", CameraInfo, self.on_camera_info, queue_size=1)
        rospy.Subscriber("urgr/skeleton", Skeleton2D, self.on_skeleton, queue_size=5)

    def publish_camera_mount(self, mount, camera_frame):
        if not (isinstance(mount, list) and len(mount) == 3 and all(isinstance(v, (int, float)) for v in mount)):
            raise ValueError("parameter ~camera_mount must be [x, y, z] in metres, got %r" % (mount,))
        t = TransformStamped()
        t.header.stamp = rospy.Time.now()
        t.header.frame_id = self.robot_frame
        t.child_frame_id = camera_frame
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = mount
        # robot (x forward, y left, z up) -> optical (z forward, x right, y down): roll -90, yaw -90 deg
        t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = (
            -0.5, 0.5, -0.5, 0.5)
        self.static_tf = tf2_ros.StaticTransformBroadcaster()
        self.static_tf.sendTransform(t)

    def send(self, markers):
        try:
            self.pub.publish(MarkerArray(markers=markers))
        except rospy.ROSException as err:
            # A callback that runs while the node shuts down finds the topic closed: nothing to draw.
            # rospy closes the topics before is_shutdown() turns true, so the closed topic is the sign.
            if not (rospy.is_shutdown() or "closed topic" in str(err)):
                raise

    def marker(self, header, marker_id, kind):
        m = Marker()
        m.header = header
        m.ns = "urgr"
        m.id = marker_id
        m.type = kind
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.lifetime = rospy.Duration(self.lifetime)
        return m

    def on_user(self, msg):
        sphere = self.marker(msg.header, USER_ID, Marker.SPHERE)
        sphere.pose.position = msg.point
        sphere.scale.x = sphere.scale.y = sphere.scale.z = 0.5
        sphere.color = colour(0.0, 0.86, 0.0, 0.8)  # urgr::kUserBoxColor, as in the image overlay
        text = self.marker(msg.header, USER_TEXT_ID, Marker.TEXT_VIEW_FACING)
        # the optical frame's y points down: "above the user" is -y
        text.pose.position = Point(x=msg.point.x, y=msg.point.y - 1.2, z=msg.point.z)
        text.scale.z = 0.4
        text.color = colour(1, 1, 1)
        distance = math.sqrt(msg.point.x ** 2 + msg.point.y ** 2 + msg.point.z ** 2)
        text.text = "user %.1f m" % distance
        self.send([sphere, text])
        self.pair(self.pending_depths, msg.header.stamp, msg.point.z)

    def on_camera_info(self, msg):
        self.camera_info = msg

    def on_skeleton(self, msg):
        if msg.skeleton:
            self.pair(self.pending_skeletons, msg.header.stamp, msg)

    def pair(self, pending, stamp, value):
        """Keeps `value` for its frame and draws the skeleton once both halves of a frame are here."""
        pending[stamp] = value
        for old in sorted(pending)[:-PENDING_FRAMES]:
            del pending[old]
        if stamp in self.pending_skeletons and stamp in self.pending_depths:
            self.draw_skeleton(self.pending_skeletons.pop(stamp), self.pending_depths.pop(stamp))

    def draw_skeleton(self, skeleton, depth):
        if self.camera_info is None:
            rospy.logwarn_once("urgr_markers: no camera/camera_info yet: the skeleton is not drawn")
            return
        points = skeleton_points(skeleton, self.camera_info, depth, self.skeleton_min_confidence)
        bones = self.marker(skeleton.header, BONES_ID, Marker.LINE_LIST)
        bones.scale.x = 0.04  # line width, metres
        bones.color = colour(1.0, 0.6, 0.1)
        for a, b in BONES:
            if a in points and b in points:
                bones.points += [points[a], points[b]]
        joints = self.marker(skeleton.header, JOINTS_ID, Marker.SPHERE_LIST)
        joints.scale.x = joints.scale.y = joints.scale.z = 0.08
        for index, point in sorted(points.items()):
            joints.points.append(point)
            joints.colors.append(colour(1.0, 0.2, 0.8) if index in WRISTS else colour(1.0, 0.6, 0.1))
        # rviz rejects an empty LINE_LIST / SPHERE_LIST: delete the figure instead.
        for m in (bones, joints):
            if not m.points:
                m.action = Marker.DELETE
        self.send([bones, joints])

    def on_state(self, msg):
        header = msg.header
        header.frame_id = self.robot_frame
        text = self.marker(header, STATE_ID, Marker.TEXT_VIEW_FACING)
        text.pose.position.z = 0.8
        text.scale.z = 0.25
        alarm = msg.estop or msg.state == "fault"
        text.color = colour(1, 0.2, 0.2) if alarm else colour(1, 1, 0.3) if msg.motion_enabled else colour(0.7, 0.7, 0.7)
        words = [msg.state.upper()]
        if msg.last_gesture:
            words.append("(%s)" % msg.last_gesture)
        if msg.estop:
            words.append("E-STOP")
        elif not msg.motion_enabled:
            words.append("motion off")
        text.text = " ".join(words)
        self.send([text])

    def on_cmd_vel(self, msg):
        arrow = self.marker(rospy.Header(stamp=rospy.Time.now(), frame_id=self.robot_frame), VELOCITY_ID,
                            Marker.ARROW)
        speed = math.hypot(msg.linear.x, msg.linear.y)
        if speed < 1e-3:
            arrow.action = Marker.DELETE  # standing still: no arrow
        else:
            arrow.points = [Point(0, 0, 0.3),
                            Point(msg.linear.x * self.arrow_scale, msg.linear.y * self.arrow_scale, 0.3)]
            arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.05, 0.1, 0.1  # shaft, head width, head length
            arrow.color = colour(0.2, 0.5, 1.0)
        self.send([arrow])


def main():
    rospy.init_node("urgr_markers")
    try:
        MarkersNode()
    except ValueError as e:
        rospy.logfatal("urgr_markers: %s", e)
        raise SystemExit(1)
    rospy.spin()


if __name__ == "__main__":
    main()
