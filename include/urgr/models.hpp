// urgr/models: Model files: the JSON sidecar contract beside each ONNX file, its sha256 check, and loading the
// net into OpenCV DNN.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/models/model_sidecar.hpp"
#include "urgr/models/onnx_net.hpp"
#include "urgr/models/sha256.hpp"
