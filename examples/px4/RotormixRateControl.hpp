// Sketch of a PX4 work-queue module running rotormix's low-level controller: it reads
// vehicle_rates_setpoint and vehicle_angular_velocity and publishes actuator_motors.
// See README.md for what was and was not verified.
#pragma once

#include <px4_platform_common/module.h>
#include <px4_platform_common/px4_work_queue/ScheduledWorkItem.hpp>
#include <uORB/Publication.hpp>
#include <uORB/Subscription.hpp>
#include <uORB/SubscriptionCallback.hpp>
#include <uORB/topics/actuator_motors.h>
#include <uORB/topics/vehicle_angular_velocity.h>
#include <uORB/topics/vehicle_rates_setpoint.h>

#include "rotormix.h"

class RotormixRateControl : public ModuleBase<RotormixRateControl>, public px4::ScheduledWorkItem {
public:
    RotormixRateControl();
    ~RotormixRateControl() override = default;

    static int task_spawn(int argc, char *argv[]);
    static int custom_command(int argc, char *argv[]);
    static int print_usage(const char *reason = nullptr);

    /// Builds and validates the controller configuration; false (with a logged reason) if invalid.
    bool init();

private:
    void Run() override;
    bool configure();
    void publish_idle(hrt_abstime timestamp);

    uORB::SubscriptionCallbackWorkItem _angular_velocity_sub{this, ORB_ID(vehicle_angular_velocity)};
    uORB::Subscription _rates_setpoint_sub{ORB_ID(vehicle_rates_setpoint)};
    uORB::Publication<actuator_motors_s> _actuator_motors_pub{ORB_ID(actuator_motors)};

    vehicle_rates_setpoint_s _rates_setpoint{};
    float _previous_rates_sp[3]{};
    hrt_abstime _previous_sp_timestamp{0};

    // rotormix objects are plain caller-owned storage: no heap, no cleanup.
    rotormix_pipeline _pipeline{};
    bool _configured{false};
    float _u_min{-1.f};
    float _u_max{1.f};
    float _mass{0.503f};
};
