# One recognition result for one camera image.
# header.stamp    = stamp of the image it was computed from; header.frame_id = that image's frame.
Header header

# Gesture ids, in the label order of the paper authors' public code.
uint8 NONE=0
uint8 POINTING=1
uint8 THUMBS_DOWN=2
uint8 THUMBS_UP=3
uint8 STOP=4
uint8 BECKONING=5

uint8 gesture                 # one of the constants above (NONE when no user or no classifier)
string gesture_name           # "none", "pointing", "thumbs_down", "thumbs_up", "stop", "beckoning"
float32 confidence            # probability of `gesture`, 0..1 (0 when no classifier ran)
float32[] probabilities       # per class, indexed by the constants above; empty when no classifier ran
bool user_found               # false: no person detected, the other user_* fields are meaningless
int32 user_id                 # the user's identity while the recognizer tracks them: 0, 1, 2, ... in order of
                              # first sighting; someone lost for longer than the tracker's max_missed frames
                              # comes back under a new one; -1 when user_found is false
sensor_msgs/RegionOfInterest user_roi   # the user's person box, in the source image's pixels
float32 detection_score       # the detector's score of the user's box
string arm                    # gesturing arm in the user's own terms: "left", "right", or "" unknown (from the
                              # body pose: the arm whose wrist is raised or held out; "" without a pose net)
float32 distance              # metres to the user, estimated from box height and camera_info; NaN if unknown
bool distance_is_upper_bound  # the user's box reaches the image's top or bottom edge: part of their height is
                              # out of view, so they are nearer than `distance` (a low camera cuts a standing
                              # person's head off from ~2.5 m in); behavior_node ends an approach on it
float32 bearing               # radians, REP-103 (positive = user to the camera's left); NaN if unknown
bool enhanced                 # HQ-Net was applied to the crop
bool hand_located             # the hand stage ran on the user: the two hand_* fields below are meaningful
sensor_msgs/RegionOfInterest hand_roi   # the square the hand classifier read, source image pixels; its centre
                              # is the hand locator's peak, unless the square reached past the image's
                              # edge and was clipped to it
float32 hand_confidence       # the hand locator's peak probability, 0..1 (diagnostic: it did not separate
                              # hits from misses on val); 0 when hand_located is false
uint16 persons                # how many people were detected in the frame
StageTimings timings          # where the time went, for this frame
