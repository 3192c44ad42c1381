# The user's body keypoints in one camera image, on urgr/skeleton beside urgr/gesture (same stamp).
# Field for field ROS4HRI's hri_msgs/Skeleton2D (REP-155; not in Debian, so mirrored like HighCmd): a
# bridge to /humans/bodies/<id>/skeleton2d is a copy. From a 17-point COCO pose net, NECK is the
# midpoint of the shoulders (with the lower of their two confidences).
uint8 NOSE=0
uint8 NECK=1
uint8 RIGHT_SHOULDER=2
uint8 RIGHT_ELBOW=3
uint8 RIGHT_WRIST=4
uint8 LEFT_SHOULDER=5
uint8 LEFT_ELBOW=6
uint8 LEFT_WRIST=7
uint8 RIGHT_HIP=8
uint8 RIGHT_KNEE=9
uint8 RIGHT_ANKLE=10
uint8 LEFT_HIP=11
uint8 LEFT_KNEE=12
uint8 LEFT_ANKLE=13
uint8 LEFT_EYE=14
uint8 RIGHT_EYE=15
uint8 LEFT_EAR=16
uint8 RIGHT_EAR=17
# header.stamp and frame_id: the image's (as urgr/gesture's)
Header header
# 18 points in the order above when the user's pose was estimated; empty otherwise
NormalizedPointOfInterest2D[] skeleton
