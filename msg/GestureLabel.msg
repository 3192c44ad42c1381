# Ground truth for the camera image with the same header.stamp (for offline evaluation bags).
Header header
uint8 gesture                 # GestureStamped constants
string gesture_name
float32 distance              # true distance to the user in metres; NaN if unknown
string arm                    # "left", "right" or ""
