// urgr/robot: The robots urgr drives, in core terms: the Go1's high-level command and ranges, and a simulated Go1
// that the tests and the demo drive.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/robot/behavior_command.hpp"
#include "urgr/robot/go1_sim.hpp"
