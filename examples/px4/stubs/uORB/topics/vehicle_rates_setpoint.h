// MINIMAL STAND-IN for PX4's generated uORB/topics/vehicle_rates_setpoint.h (msg/VehicleRatesSetpoint.msg).
#pragma once
#include <stdint.h>
#include <uORB/uORB.h>
struct vehicle_rates_setpoint_s {
    uint64_t timestamp;  // us
    float roll;          // rad/s, FRD body frame
    float pitch;         // rad/s
    float yaw;           // rad/s
    float thrust_body[3]; // normalized thrust in FRD body frame, [-1, 1]
    bool reset_integral;
};
ORB_DECLARE(vehicle_rates_setpoint, vehicle_rates_setpoint_s);
