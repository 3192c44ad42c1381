// urgr/behavior: From gestures to motion: the behaviour state machine, its configuration and input checks, the
// robot-neutral motion intent it emits, and the robot adapters (by name) that turn the intent into a
// robot's commands.
// Includes every header of the group; a file of a lower group never includes a higher one
// (test/tools/check_include_layers.py).
#pragma once

#include "urgr/behavior/behavior.hpp"
#include "urgr/behavior/behavior_config.hpp"
#include "urgr/behavior/behavior_input.hpp"
#include "urgr/behavior/cmd_vel_adapter.hpp"
#include "urgr/behavior/go1_adapter.hpp"
#include "urgr/behavior/motion_intent.hpp"
#include "urgr/behavior/robot_adapter.hpp"
