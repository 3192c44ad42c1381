# urgr_node / urgr/RecognizerNodelet defaults. Every parameter is documented in docs/PARAMETERS.md.
# The models come from models/recognizer.json (the person detector, the body-pose net and the hand
# stage); a model parameter naming a file overrides it, `none` switches that stage off. The gesture classifier is
# classifier_model (GViT) or the hand stage (hand_locator_model + hand_classifier_model), never both.
# How the hand stage reads its locator: model = as the hand classifier sidecar says (the shipped one:
# with its mirror image, +2.1 points on the synthetic test, ~18 ms more per frame for the shipped
# two-locator pair); on | off force it. With async_search the mirror read does not hold 30 frames/s
# on 2 cores: off keeps it, or the one-locator pair in models/single_locator/ (docs/BENCHMARKS.md).
hand_mirror_read: model
# The manifest's quick read: the one-locator pair (no mirror image) reads first and its answer stands
# where it is at least the manifest's min_confidence sure (0.95: the synthetic val and test accuracy of
# the full pair unchanged); the full pair reads the other frames. On the demo clip it answers ~2 frames
# in 3 and the hand stage's mean cost falls from ~32 to ~16 ms. false: the full pair reads every frame.
hand_quick_read: true
hand_from_pose: false        # centre the hand stage's crop on the pose's hand (past the gesturing wrist)
                             # instead of the locator's peak; off: measured worse on the synthetic val split
hand_pose_prior_gain: 8.0         # the pose's hands as a prior on the locator's heat map (logits at a hand); 0: off
hand_pose_prior_sigma: 0.1        # the prior's width over the person box height
hand_pose_prior_idle_weight: 0.25 # a hanging arm's hand weighs this much of a raised one's
hand_landmarks_min_forearm_px: 40.0     # read the gesturing hand's landmarks where the forearm is this long
hand_landmarks_side_over_forearm: 1.6   # their crop's side over the forearm length
score_threshold: 0.35        # person detector confidence to keep a box
nms_threshold: 0.5           # IoU above which overlapping person boxes are merged
threads: 2                   # OpenCV threads for the nets (the robot's CPU has few cores)
pipelined: true              # person search | HQ-Net + the classifier of the previous frame on a second thread
# When the person search runs (docs/BENCHMARKS.md): every 3rd frame with no zoomed tile per search while
# the user is tracked: urgr_bench 22 frames/s (p95 ~164 ms), within a point of searching every frame on
# a clip whose arms rise over 0.4 s (its gain on the committed demo clips comes from their pose cuts every
# 3 frames). config/recognizer_realtime.yaml: the search on its own thread, 30 frames/s, p95 ~70 ms.
detect_every: 3              # person search on every Nth frame; the frames between get the last search's boxes
tiles_per_frame_tracked: 0   # zoomed tiles per search while the user is tracked (1: more bystanders found, slower)
predict_motion: false        # between searches move the boxes by their tracks' velocity (measured worse: hold them)
follow_pose: true            # between searches the user's box follows the body pose (head, torso, legs; the arms widen it)
async_search: false          # person search on its own thread: every frame a gesture (needs pipelined; detect_every N:
                             # while the user is tracked, every Nth frame offered to it)
max_search_age: 0.5          # s, async_search: a frame whose newest search is older has no user (gesture none)
scene_cut_threshold: 8.0     # grey levels: a frame this unlike the one before forgets the people tracked and is searched (0: off)
detector_input_size: 0        # detector net input side; 0 = the sidecar's 416 (320: ~1.7x faster, misses far people)
small_person_search: true     # zoomed tiles + a window around the tracked user (finds 25 m users)
user_policy: highest_score    # who becomes the user when nobody is tracked: highest_score | largest_box | gesturing
gesture_candidates: 3         # user_policy gesturing: people read per search with several in view (user, best others)
gesture_handover: 0.8         # user_policy gesturing: a user reading NONE hands over to someone gesturing at this
user_start_score: 0.0         # a person becomes the user once a box of theirs scored this (0 = score_threshold); 0.45 cuts false people on real photos 0.18 -> 0.05/view
user_min_height_ratio: 0.0    # ... and with a box at least this many times as tall as wide (0 = any shape)
hqnet_max_diagonal_px: 230.0 # HQ-Net restores the crop when the user's box diagonal is below this
crop_ratio: 0.0              # the crop rule's a (box + diag/a per side); 0 = the classifier (or hand locator) sidecar's
person_height_m: 1.7         # height prior for the range estimate
image_transport: raw         # raw | compressed (over Wi-Fi) | theora
user_frame: urgr_user        # tf frame published at the user's estimated position
max_future_stamp_s: 0.1      # s: a frame stamped further ahead of ROS time is not processed
