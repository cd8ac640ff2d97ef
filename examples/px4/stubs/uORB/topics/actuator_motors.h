// MINIMAL STAND-IN for PX4's generated uORB/topics/actuator_motors.h (msg/ActuatorMotors.msg).
#pragma once
#include <stdint.h>
#include <uORB/uORB.h>
struct actuator_motors_s {
    static constexpr uint8_t NUM_CONTROLS = 12;
    uint64_t timestamp;        // us
    uint64_t timestamp_sample; // us
    uint16_t reversible_flags;
    float control[12];         // [0, 1] (or [-1, 1] if reversible); NaN = disarmed
};
ORB_DECLARE(actuator_motors, actuator_motors_s);
