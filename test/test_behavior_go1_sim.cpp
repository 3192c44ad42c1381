// The Go1 simulator's mode model: what the rostests and the demo rely on.
#include <gtest/gtest.h>

#include <cmath>

#include "urgr/common/error.hpp"
#include "urgr/robot/go1_sim.hpp"

namespace urgr {
namespace {

constexpr double kDt = 0.01;

Go1Command walk(double vx, double vy, double yaw_speed = 0.0) {
  Go1Command c;
  c.mode = Go1Mode::Walk;
  c.gait = Go1Gait::Trot;
  c.vx = vx;
  c.vy = vy;
  c.yaw_speed = yaw_speed;
  return c;
}

Go1Command mode(Go1Mode m) {
  Go1Command c;
  c.mode = m;
  return c;
}

struct SimDriver {
  Go1Sim sim{Go1SimParams{}};
  double now = 0.0;
  // Streams `command` at 50 Hz for `seconds`, stepping the sim at 100 Hz.
  void stream(const Go1Command& command, double seconds) {
    for (double end = now + seconds; now < end - 1e-9;) {
      if (std::fmod(now + 1e-9, 0.02) < kDt) {
        sim.command(command, Go1Ranges::kHead0, Go1Ranges::kHead1, Go1Ranges::kLevelFlagHigh, now);
      }
      now += kDt;
      sim.step(now);
    }
  }
  void wait(double seconds) {
    for (double end = now + seconds; now < end - 1e-9;) {
      now += kDt;
      sim.step(now);
    }
  }
};

TEST(Go1Sim, WalksAtTheCommandedVelocityWithAccelerationLimits) {
  SimDriver d;
  d.sim.step(0.0);
  d.stream(walk(1.0, 0.0), 0.2);
  EXPECT_LE(d.sim.state().vx, d.sim.params().max_linear_accel * 0.2 + 1e-6);
  d.stream(walk(1.0, 0.0), 2.0);
  EXPECT_NEAR(d.sim.state().vx, 1.0, 1e-6);
  EXPECT_GT(d.sim.state().x, 1.5);
  EXPECT_NEAR(d.sim.state().y, 0.0, 1e-9);
  EXPECT_EQ(d.sim.state().mode, Go1Mode::Walk);
}

TEST(Go1Sim, BodyFrameVelocityIsRotatedIntoOdom) {
  SimDriver d;
  d.sim.step(0.0);
  d.stream(walk(0.0, 0.0, 1.0), 1.0 + 0.25);  // turn roughly 1 rad
  const double yaw = d.sim.state().yaw;
  EXPECT_GT(yaw, 0.5);
  d.stream(walk(0.0, 0.5), 2.0);  // walk to the robot's left
  const double heading = std::atan2(d.sim.state().y, d.sim.state().x);
  EXPECT_NEAR(std::remainder(heading - (yaw + M_PI / 2), 2 * M_PI), 0.0, 0.3);
}

TEST(Go1Sim, BelowTheMinimumSpeedItDoesNotMove) {
  SimDriver d;
  d.sim.step(0.0);
  d.stream(walk(0.15, 0.0), 2.0);
  EXPECT_EQ(d.sim.state().x, 0.0);
}

TEST(Go1Sim, StopsByItselfWhenCommandsStop) {
  SimDriver d;
  d.sim.step(0.0);
  d.stream(walk(1.0, 0.0), 2.0);
  d.wait(d.sim.params().command_timeout_s - 0.02);
  EXPECT_NEAR(d.sim.state().vx, 1.0, 1e-6) << "still within the command timeout";
  d.wait(0.04 + 1.0 / d.sim.params().max_linear_accel);
  EXPECT_TRUE(d.sim.state().command_timed_out);
  EXPECT_EQ(d.sim.state().vx, 0.0);
}

TEST(Go1Sim, IgnoresAWrongLevelFlag) {
  Go1Sim sim{Go1SimParams{}};
  sim.step(0.0);
  for (int i = 1; i <= 100; ++i) {
    EXPECT_FALSE(sim.command(walk(1.0, 0.0), Go1Ranges::kHead0, Go1Ranges::kHead1, 0xFF, i * kDt));
    sim.step(i * kDt);
  }
  EXPECT_EQ(sim.state().x, 0.0);
  EXPECT_EQ(sim.state().ignored_commands, 100u);
}

TEST(Go1Sim, StandDownTakesItsTimeAndALyingRobotIgnoresWalking) {
  SimDriver d;
  d.sim.step(0.0);
  const Go1SimParams& p = d.sim.params();
  d.stream(mode(Go1Mode::StandDown), p.stand_down_time_s / 2);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::StandingDown);
  EXPECT_GT(d.sim.state().body_height, p.lying_height_m + 0.01);
  d.stream(mode(Go1Mode::StandDown), p.stand_down_time_s / 2 + 0.05);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::Lying);
  EXPECT_NEAR(d.sim.state().body_height, p.lying_height_m, 1e-9);

  d.stream(walk(1.0, 0.0), 2.0);
  EXPECT_EQ(d.sim.state().x, 0.0) << "walking needs a stand-up first";
  EXPECT_EQ(d.sim.state().mode, Go1Mode::StandDown);

  d.stream(mode(Go1Mode::StandUp), p.stand_up_time_s / 2);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::StandingUp);
  EXPECT_EQ(d.sim.state().mode, Go1Mode::StandUp);
  d.stream(mode(Go1Mode::StandUp), p.stand_up_time_s / 2 + 0.05);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::Standing);
  d.stream(walk(1.0, 0.0), 1.0);
  EXPECT_GT(d.sim.state().x, 0.2);
}

TEST(Go1Sim, StandDownWhileWalkingStopsFirst) {
  SimDriver d;
  d.sim.step(0.0);
  d.stream(walk(1.0, 0.0), 1.5);
  d.stream(mode(Go1Mode::StandDown), 0.3);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::Standing) << "still decelerating";
  d.stream(mode(Go1Mode::StandDown), 3.0);
  EXPECT_EQ(d.sim.state().posture, Go1SimPosture::Lying);
}

TEST(Go1Sim, ForceStandTiltsTowardEulerAndBack) {
  SimDriver d;
  d.sim.step(0.0);
  Go1Command tilt = mode(Go1Mode::ForceStand);
  tilt.euler = {0.0, 0.3, 0.0};
  d.stream(tilt, 0.1);
  EXPECT_LE(d.sim.state().euler[1], d.sim.params().euler_rate * 0.1 + 1e-6);
  d.stream(tilt, 1.0);
  EXPECT_NEAR(d.sim.state().euler[1], 0.3, 1e-6);
  EXPECT_EQ(d.sim.state().x, 0.0);
  d.stream(mode(Go1Mode::Idle), 1.0);
  EXPECT_NEAR(d.sim.state().euler[1], 0.0, 1e-6);
}

TEST(Go1Sim, RejectsBadParameters) {
  Go1SimParams p;
  p.stand_up_time_s = 0.0;
  EXPECT_THROW(Go1Sim{p}, Error);
  p = Go1SimParams{};
  p.lying_height_m = 0.5;
  EXPECT_THROW(Go1Sim{p}, Error);
}

}  // namespace
}  // namespace urgr
