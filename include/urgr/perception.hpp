// urgr/perception: From a camera frame to the user's gesture: the crop rule, the person detector (and its decoders by
// sidecar kind), the person search and tracking, HQ-Net, the body pose, the gesture models (by sidecar
// kind), the recognizer and its pipelined form, the model manifest, the camera model and the overlay.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/perception/annotate.hpp"
#include "urgr/perception/async_person_search.hpp"
#include "urgr/perception/camera_model.hpp"
#include "urgr/perception/crop.hpp"
#include "urgr/perception/degradation.hpp"
#include "urgr/perception/detector_decoder.hpp"
#include "urgr/perception/frame_source.hpp"
#include "urgr/perception/gesture_classifier.hpp"
#include "urgr/perception/gesture_model.hpp"
#include "urgr/perception/hand_landmarks.hpp"
#include "urgr/perception/hand_stage.hpp"
#include "urgr/perception/model_manifest.hpp"
#include "urgr/perception/person_detector.hpp"
#include "urgr/perception/person_finder.hpp"
#include "urgr/perception/pipelined_recognizer.hpp"
#include "urgr/perception/pose_estimator.hpp"
#include "urgr/perception/pose_reading.hpp"
#include "urgr/perception/recognizer.hpp"
#include "urgr/perception/scene_cut.hpp"
#include "urgr/perception/super_resolver.hpp"
#include "urgr/perception/user_follower.hpp"
