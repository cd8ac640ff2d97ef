// MINIMAL STAND-IN for PX4's generated uORB/topics/vehicle_angular_velocity.h (msg/VehicleAngularVelocity.msg).
#pragma once
#include <stdint.h>
#include <uORB/uORB.h>
struct vehicle_angular_velocity_s {
    uint64_t timestamp;        // us
    uint64_t timestamp_sample; // us
    float xyz[3];              // rad/s, FRD body frame
    float xyz_derivative[3];   // rad/s^2
};
ORB_DECLARE(vehicle_angular_velocity, vehicle_angular_velocity_s);
