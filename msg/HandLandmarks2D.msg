# The gesturing hand's 21 landmarks in one camera image, on urgr/hand_landmarks beside urgr/gesture
# (same stamp), one per frame while a hand-landmark model runs: MediaPipe Hands' points, read where
# the user is near enough for the hand to be ~32 px or more (nearer than ~3 m on a 640x480 webcam).
uint8 WRIST=0
uint8 THUMB_CMC=1
uint8 THUMB_MCP=2
uint8 THUMB_IP=3
uint8 THUMB_TIP=4
uint8 INDEX_FINGER_MCP=5
uint8 INDEX_FINGER_PIP=6
uint8 INDEX_FINGER_DIP=7
uint8 INDEX_FINGER_TIP=8
uint8 MIDDLE_FINGER_MCP=9
uint8 MIDDLE_FINGER_PIP=10
uint8 MIDDLE_FINGER_DIP=11
uint8 MIDDLE_FINGER_TIP=12
uint8 RING_FINGER_MCP=13
uint8 RING_FINGER_PIP=14
uint8 RING_FINGER_DIP=15
uint8 RING_FINGER_TIP=16
uint8 PINKY_MCP=17
uint8 PINKY_PIP=18
uint8 PINKY_DIP=19
uint8 PINKY_TIP=20
# header.stamp and frame_id: the image's (as urgr/gesture's)
Header header
# the hand's arm, the user's own: "left" or "right" (GestureStamped.arm); "" when no hand was read
string side
# the net's confidence that its crop holds a hand, 0..1 (a weak hand detector: check it)
float32 presence
# 21 points in the order above (c = presence) when a hand was read; empty otherwise
NormalizedPointOfInterest2D[] landmarks
