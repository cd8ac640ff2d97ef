// Sketch of a PX4 work-queue module built on rotormix (see RotormixRateControl.hpp, README.md).
#include "RotormixRateControl.hpp"

#include <string.h>

namespace {

constexpr float kSampleTime = 0.001f; // s: the gyro-driven 1 kHz loop
constexpr float kGravity = 9.81f;

// Logs a rotormix status with its stable name and explanation.
bool ok(rotormix_status status, const char *what) {
    if (status == ROTORMIX_STATUS_OK) {
        return true;
    }
    PX4_ERR("rotormix %s: %s (%s)", what, rotormix_status_name(status), rotormix_status_describe(status));
    return false;
}

} // namespace

RotormixRateControl::RotormixRateControl() : ScheduledWorkItem(MODULE_NAME, px4::wq_configurations::rate_ctrl) {}

bool RotormixRateControl::init() {
    _configured = configure();
    if (!_configured) {
        return false;
    }
    // Run on every new gyro sample.
    return _angular_velocity_sub.registerCallback();
}

bool RotormixRateControl::configure() {
    // In a real module these come from PX4 parameters; here: the paper's reference vehicle.
    rotormix_rotor_params rotor{};
    rotor.thrust = {0.5f, 1.1f, 1.2f};                 // f(u) = k2 u^2 + k1 u + k0, N (eq. 3)
    rotor.torque_model = ROTORMIX_TORQUE_MODEL_POLYNOMIAL;
    rotor.torque = {0.00903f, 0.01929f, 0.01956f};     // tau(u), N m (eq. 4)
    rotor.u_min = -1.f;
    rotor.u_max = 1.f;
    _u_min = rotor.u_min;
    _u_max = rotor.u_max;

    rotormix_rotor_model model;
    if (!ok(rotormix_rotor_model_init(&model, &rotor), "rotor model")) {
        return false;
    }

    static rotormix_pipeline_config config; // 576 bytes: keep it off the work-queue stack
    memset(&config, 0, sizeof(config));
    config.mass = _mass;
    const float inertia[3] = {2.5e-3f, 2.5e-3f, 4.0e-3f}; // kg m^2, for the LQR synthesis
    config.motor = {0.011f, 0.027f}; // alpha_up, alpha_down, s (eq. 7)
    config.sample_time = kSampleTime;

    const float fitness[4] = {1.f, 1.f, 1.f, 1.f};
    rotormix_lqr_weights weights{};
    const float kp[3] = {20.f, 20.f, 10.f};
    for (int i = 0; i < 3; i++) {
        const float jk = inertia[i] * kp[i];
        weights.q_rate[i] = jk * jk;
        weights.q_torque[i] = 1e-6f;
        weights.r[i] = 1.f;
    }

    config.saturation.scheme = ROTORMIX_SATURATION_SCHEME_PRIORITIZING; // Algorithm 1
    config.saturation.assured_yaw_torque = 0.01f;                        // N m

    return ok(rotormix_airframe_init_quad_x(&config.airframe, 0.17f), "airframe") &&
           ok(rotormix_rotor_set_init(&config.rotors, &model, fitness), "rotor set") &&
           ok(rotormix_rate_controller_init_lqr(&config.controller, inertia, &config.motor, &weights,
                                                ROTORMIX_GAIN_SYNTHESIS_DISCRETE, kSampleTime),
              "LQR synthesis") &&
           ok(rotormix_mixer_init_iterative(&config.mixer, 3, false), "mixer") &&
           ok(rotormix_pipeline_init(&_pipeline, &config), "pipeline");
}

void RotormixRateControl::publish_idle(hrt_abstime timestamp) {
    actuator_motors_s motors{};
    motors.timestamp = hrt_absolute_time();
    motors.timestamp_sample = timestamp;
    for (int i = 0; i < actuator_motors_s::NUM_CONTROLS; i++) {
        motors.control[i] = NAN; // PX4: NaN = motor disarmed/off
    }
    _actuator_motors_pub.publish(motors);
}

void RotormixRateControl::Run() {
    if (should_exit()) {
        _angular_velocity_sub.unregisterCallback();
        exit_and_cleanup();
        return;
    }

    vehicle_angular_velocity_s angular_velocity;
    if (!_configured || !_angular_velocity_sub.update(&angular_velocity)) {
        return;
    }

    if (_rates_setpoint_sub.update(&_rates_setpoint)) {
        // Feed-forward d(omega_des)/dt by differencing successive setpoints.
        const float dt = (_previous_sp_timestamp != 0)
                             ? (float)(_rates_setpoint.timestamp - _previous_sp_timestamp) * 1e-6f
                             : 0.f;
        _previous_sp_timestamp = _rates_setpoint.timestamp;
        (void)dt; // a real module would low-pass filter the derivative; the sketch sends zero
    }

    // PX4 body frame is FRD (x forward, y right, z down); the paper's and rotormix's is FLU
    // (x forward, y left, z up): flip y and z.
    rotormix_pipeline_input in{};
    in.setpoint.rate[0] = _rates_setpoint.roll;
    in.setpoint.rate[1] = -_rates_setpoint.pitch;
    in.setpoint.rate[2] = -_rates_setpoint.yaw;
    in.rate[0] = angular_velocity.xyz[0];
    in.rate[1] = -angular_velocity.xyz[1];
    in.rate[2] = -angular_velocity.xyz[2];
    // thrust_body[2] is the normalized collective thrust along FRD z (negative = up), in [-1, 0].
    // A real module maps it to c (m/s^2) with the vehicle's thrust model; the sketch scales hover.
    in.collective_thrust = -_rates_setpoint.thrust_body[2] * 2.f * kGravity;

    rotormix_pipeline_output out;
    const rotormix_status status = rotormix_pipeline_step(&_pipeline, &in, &out);
    if (status != ROTORMIX_STATUS_OK && status != ROTORMIX_STATUS_NON_FINITE_INPUT) {
        ok(status, "step");
        publish_idle(angular_velocity.timestamp_sample);
        return;
    }
    // On NON_FINITE_INPUT, out.commands holds the safe commands (the last valid ones).

    actuator_motors_s motors{};
    motors.timestamp_sample = angular_velocity.timestamp_sample;
    // rotormix commands are in [u_min, u_max]; actuator_motors.control is [0, 1] (or [-1, 1] for
    // reversible motors). Map linearly, and reorder from the paper's numbering (1 front left,
    // 2 front right, 3 rear right, 4 rear left) to the airframe's PX4 motor order as configured
    // in the control-allocation parameters (identity here).
    for (int i = 0; i < 4; i++) {
        motors.control[i] = (out.commands[i] - _u_min) / (_u_max - _u_min);
    }
    for (int i = 4; i < actuator_motors_s::NUM_CONTROLS; i++) {
        motors.control[i] = NAN;
    }
    // out.stages (ROTORMIX_STAGE_* bits) says which stage of Algorithm 1 acted: a real module
    // would report it in control_allocator_status.
    motors.timestamp = hrt_absolute_time();
    _actuator_motors_pub.publish(motors);
}

int RotormixRateControl::task_spawn(int argc, char *argv[]) {
    (void)argc;
    (void)argv;
    RotormixRateControl *instance = new RotormixRateControl();
    if (instance == nullptr) {
        return PX4_ERROR;
    }
    _object.store(instance);
    _task_id = task_id_is_work_queue;
    if (instance->init()) {
        return PX4_OK;
    }
    delete instance;
    _object.store(nullptr);
    _task_id = -1;
    return PX4_ERROR;
}

int RotormixRateControl::custom_command(int argc, char *argv[]) {
    (void)argc;
    (void)argv;
    return print_usage("unknown command");
}

int RotormixRateControl::print_usage(const char *reason) {
    if (reason != nullptr) {
        PX4_WARN("%s", reason);
    }
    PRINT_MODULE_DESCRIPTION("Body-rate control, thrust mixing and prioritizing saturation (rotormix).");
    return 0;
}

extern "C" __EXPORT int rotormix_rate_control_main(int argc, char *argv[]) {
    return RotormixRateControl::main(argc, argv);
}
