// urgr/data: Datasets, evaluation and replay: the labelled-dataset format, accuracy reports, and the behaviour
// replayed over recorded gestures.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/data/behavior_replay.hpp"
#include "urgr/data/dataset.hpp"
#include "urgr/data/evaluation.hpp"
