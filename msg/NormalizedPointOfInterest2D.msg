# One keypoint of a Skeleton2D: field for field ROS4HRI's hri_msgs/NormalizedPointOfInterest2D (REP-155).
float32 x   # column over the image width, 0..1 (NaN when the keypoint was not estimated)
float32 y   # row over the image height, 0..1
float32 c   # confidence, 0..1
