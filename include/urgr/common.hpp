// urgr/common: What every part of the core shares: the gesture list (gestures.def, the one source of the classes),
// errors and their text, image-file reading, the package's files, heap tuning.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/common/error.hpp"
#include "urgr/common/exception_text.hpp"
#include "urgr/common/gesture.hpp"
#include "urgr/common/heap_tuning.hpp"
#include "urgr/common/image_file.hpp"
#include "urgr/common/package_files.hpp"
#include "urgr/common/registry.hpp"
#include "urgr/common/stopwatch.hpp"
