# Milliseconds spent per stage of the recognizer on one frame (0 when a stage did not run).
float32 convert_ms
float32 detect_ms
float32 crop_ms
float32 enhance_ms
float32 classify_ms
float32 pose_ms       # the body-pose net on the user
float32 total_ms
