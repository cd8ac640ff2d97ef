// rotormix's one allocation call against PX4's control allocator (ControlAllocationSequentialDesaturation),
// on the same inputs in the same process. Built and run by scripts/px4-compare.sh, which compiles
// PX4's unmodified allocator sources from ../shared/px4 next to this file (they are never copied
// into this repository).
//
// Setup (the same as benches/common/mod.rs, module hotpath): quad X with rotors at (+-1, +-1) m,
// 1 N full thrust per rotor (thrust = command on [0, 1]); rotormix with a constant kappa of 0.05 m
// or tau(u) = 0.05 (0.9 u + 0.2 u^2) N m, the iterative mixer with 3 iterations and Algorithm 1
// with an assured yaw torque of 0; PX4 with the same geometry (FRD: y and z flipped), CT 1,
// KM = -s_i 0.05, setNormalizeRPY(true), bounds [0, 1], MC_AIRMODE 0, 1 or 2. The timed PX4 call is
// setControlSetpoint + allocate() + clipActuatorSetpoint(); the timed rotormix call is
// rotormix_allocate (and, for reference, the three fine-grained calls solve, saturate, commands).
// Inputs: 1024 desired wrenches per set from the generator and seed of benches/common/mod.rs, all
// unsaturated or all saturating for rotormix under both kappa models.
//
//   harness time [reps] [calls]     median of per-repetition medians (ns per call), A/B interleaved
//   harness count <variant> <set> <calls>   runs one variant (for callgrind); variant "noop" = loop
//   harness check                   PX4 airmode 1 vs rotormix (constant kappa) on the unsaturated set
#include <ControlAllocationSequentialDesaturation.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>
#include <x86intrin.h>

#include "rotormix.h"

int32_t g_px4_param_store[(int)px4::params::COUNT];

namespace {

constexpr int kDemands = 1024;
constexpr uint64_t kSeed = 0x0005EED0F0B1A5EDull;
const float kX[4] = {1.f, 1.f, -1.f, -1.f};  // rotormix body frame: x forward, y left, z up (eq. 1)
const float kY[4] = {1.f, -1.f, -1.f, 1.f};
const float kS[4] = {1.f, -1.f, 1.f, -1.f};  // drag-torque signs about z up

volatile float g_sink;

void ok(rotormix_status s, const char *what) {
    if (s != ROTORMIX_STATUS_OK) {
        std::fprintf(stderr, "harness: %s: %s\n", what, rotormix_status_name(s));
        std::exit(2);
    }
}

// SplitMix64 and uniform in [-1, 1), as benches/common/mod.rs.
struct Rng {
    uint64_t s;
    uint64_t next() {
        s += 0x9E3779B97F4A7C15ull;
        uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double uniform() { return (double)(next() >> 11) / 4503599627370496.0 - 1.0; }
};

// ---- rotormix ----------------------------------------------------------------------------------

struct Rotormix {
    rotormix_airframe frame;
    rotormix_rotor_set rotors;
    rotormix_mixer mixer;
    rotormix_saturation_config saturation;
    rotormix_allocator allocator;

    explicit Rotormix(bool kappa_of_f) {
        rotormix_rotor_params p;
        std::memset(&p, 0, sizeof p);
        p.thrust.k1 = 1.f;  // f(u) = u, N
        p.u_min = 0.f;
        p.u_max = 1.f;
        if (kappa_of_f) {
            p.torque_model = ROTORMIX_TORQUE_MODEL_POLYNOMIAL;  // tau(u) = 0.05 (0.9 u + 0.2 u^2)
            p.torque.k2 = 0.01f;
            p.torque.k1 = 0.045f;
        } else {
            p.torque_model = ROTORMIX_TORQUE_MODEL_CONSTANT_KAPPA;
            p.kappa = 0.05f;
        }
        rotormix_rotor_model model;
        ok(rotormix_rotor_model_init(&model, &p), "rotor model");
        ok(rotormix_rotor_set_init_uniform(&rotors, &model), "rotor set");
        ok(rotormix_airframe_init_rotors(&frame, kX, kY, kS), "airframe");
        ok(rotormix_mixer_init_iterative(&mixer, 3, false), "mixer");
        saturation.scheme = ROTORMIX_SATURATION_SCHEME_PRIORITIZING;
        saturation.assured_yaw_torque = 0.f;
        ok(rotormix_allocator_init(&allocator, &frame, &rotors, &mixer, &saturation), "allocator");
    }

    // The one call.
    void allocate(const rotormix_wrench &w, rotormix_allocation &out) const { rotormix_allocate(&allocator, &w, &out); }

    // The three fine-grained calls: solve, saturate, commands.
    void three_calls(const rotormix_wrench &w, rotormix_allocation &out) const {
        rotormix_mix mix;
        rotormix_saturation_output sat;
        rotormix_mixer_solve(&mixer, &frame, &rotors, &w, &mix);
        rotormix_saturate(&saturation, &frame, &rotors, &w, &mix, &sat);
        rotormix_rotor_set_commands(&rotors, sat.thrusts, out.commands);
    }
};

// ---- PX4 ---------------------------------------------------------------------------------------

struct Px4 : ControlAllocationSequentialDesaturation {
    explicit Px4(int airmode) {
        // MC_AIRMODE is read from the parameter store when the parameters are updated (PX4:
        // param_get() on update).
        g_px4_param_store[(int)px4::params::MC_AIRMODE] = airmode;
        updateParameters();
        matrix::Matrix<float, NUM_AXES, NUM_ACTUATORS> b;
        b.setZero();
        for (int i = 0; i < 4; i++) {
            // computeEffectivenessMatrix: moment = ct p x axis - ct km axis, thrust = ct axis, with
            // p = (x, -y, 0) and axis (0, 0, -1) in FRD, ct = 1 and km = -s_i 0.05 (our yaw about z
            // up is s_i kappa f_i, i.e. -s_i kappa f_i about z down).
            const matrix::Vector3f p(kX[i], -kY[i], 0.f), axis(0.f, 0.f, -1.f);
            const float km = -kS[i] * 0.05f;
            const matrix::Vector3f moment = p.cross(axis) - km * axis;
            for (int j = 0; j < 3; j++) {
                b(j, i) = moment(j);
                b(j + 3, i) = axis(j);
            }
        }
        ActuatorVector zero;
        zero.setZero();
        setNormalizeRPY(true);
        setEffectivenessMatrix(b, zero, zero, 4, true);
        matrix::Vector<float, NUM_AXES> c;
        c.setZero();
        setControlSetpoint(c);
        allocate();  // computes the normalized pseudo-inverse and its scale
    }

    // The normalized control setpoint for a desired wrench in rotormix's frame (torque N m about
    // x forward, y left, z up; collective thrust N up).
    matrix::Vector<float, NUM_AXES> control(const rotormix_wrench &w) const {
        matrix::Vector<float, NUM_AXES> c;
        c.setZero();
        c(ROLL) = w.torque[0] * _control_allocation_scale(ROLL);
        c(PITCH) = -w.torque[1] * _control_allocation_scale(PITCH);
        c(YAW) = -w.torque[2] * _control_allocation_scale(YAW);
        c(THRUST_Z) = -w.collective_thrust * _control_allocation_scale(THRUST_Z);
        return c;
    }
};

// ---- inputs ------------------------------------------------------------------------------------

struct Inputs {
    std::vector<rotormix_wrench> rm[2];                       // unsaturated, saturating
    std::vector<matrix::Vector<float, 6>> px4[2];
};

Inputs make_inputs(const Rotormix &c, const Rotormix &k, const Px4 &px4) {
    Inputs in;
    Rng rng{kSeed};
    for (int set = 0; set < 2; set++) {
        const bool saturating = set == 1;
        const double t = saturating ? 1.2 : 0.3, tz = saturating ? 0.2 : 0.02;
        const double lo = saturating ? 0.4 : 1.2, hi = saturating ? 3.8 : 2.8;
        while ((int)in.rm[set].size() < kDemands) {
            const double d[4] = {rng.uniform() * t, rng.uniform() * t, rng.uniform() * tz, rng.uniform()};
            const double f = lo + (hi - lo) * 0.5 * (1.0 + d[3]);
            rotormix_wrench w;
            w.torque[0] = (float)d[0];
            w.torque[1] = (float)d[1];
            w.torque[2] = (float)d[2];
            w.collective_thrust = (float)f;
            rotormix_allocation a, b;
            if (rotormix_allocate(&c.allocator, &w, &a) != ROTORMIX_STATUS_OK ||
                rotormix_allocate(&k.allocator, &w, &b) != ROTORMIX_STATUS_OK) {
                continue;
            }
            if ((a.stages != 0) == saturating && (b.stages != 0) == saturating) {
                in.rm[set].push_back(w);
                in.px4[set].push_back(px4.control(w));
            }
        }
    }
    return in;
}

// ---- the variants ------------------------------------------------------------------------------

enum Variant { kPx4Am0, kPx4Am1, kPx4Am2, kRmConst, kRmKappa, kRm3Const, kRm3Kappa, kVariants, kNoop = kVariants };
const char *const kNames[] = {"px4_airmode0", "px4_airmode1", "px4_airmode2", "rotormix_const",
                              "rotormix_kappa", "rotormix_3calls_const", "rotormix_3calls_kappa", "noop"};

struct Bench {
    Rotormix rm_const{false}, rm_kappa{true};
    Px4 am0{0}, am1{1}, am2{2};
    Inputs in = make_inputs(rm_const, rm_kappa, am1);
    rotormix_allocation out{};

    Px4 &px4(int v) { return v == kPx4Am0 ? am0 : v == kPx4Am1 ? am1 : am2; }

    // One call of variant `v` on input `i` of set `set`.
    inline void call(int v, int set, int i) {
        switch (v) {
        case kPx4Am0:
        case kPx4Am1:
        case kPx4Am2: {
            Px4 &p = px4(v);
            p.setControlSetpoint(in.px4[set][i]);
            p.allocate();
            p.clipActuatorSetpoint();
            g_sink = p.getActuatorSetpoint()(0);
            break;
        }
        case kRmConst: rm_const.allocate(in.rm[set][i], out); g_sink = out.commands[0]; break;
        case kRmKappa: rm_kappa.allocate(in.rm[set][i], out); g_sink = out.commands[0]; break;
        case kRm3Const: rm_const.three_calls(in.rm[set][i], out); g_sink = out.commands[0]; break;
        case kRm3Kappa: rm_kappa.three_calls(in.rm[set][i], out); g_sink = out.commands[0]; break;
        default: g_sink = in.rm[set][i].collective_thrust; break;
        }
    }
};

inline uint64_t tick_begin() {
    _mm_lfence();
    const uint64_t t = __rdtsc();
    _mm_lfence();
    return t;
}

inline uint64_t tick_end() {
    unsigned aux;
    const uint64_t t = __rdtscp(&aux);
    _mm_lfence();
    return t;
}

double now_s() {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC_RAW, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// TSC ticks per nanosecond, against the monotonic clock over 200 ms.
double tsc_per_ns() {
    const double t0 = now_s();
    const uint64_t c0 = __rdtsc();
    while (now_s() - t0 < 0.2) {
    }
    return (double)(__rdtsc() - c0) / ((now_s() - t0) * 1e9);
}

template <class T> T median(std::vector<T> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
}

int time_all(int reps, int calls) {
    Bench b;
    const double per_ns = tsc_per_ns();
    // The timing overhead (the fences and rdtsc themselves), subtracted from every sample.
    std::vector<uint64_t> empty(100000);
    for (auto &e : empty) {
        const uint64_t t0 = tick_begin();
        e = tick_end() - t0;
    }
    const uint64_t overhead = median(empty);
    std::printf("tsc %.4f GHz, timing overhead %llu ticks subtracted\n", per_ns, (unsigned long long)overhead);
    for (int set = 0; set < 2; set++) {
        std::vector<double> rep_medians[kVariants];
        std::vector<uint64_t> samples(calls);
        for (int r = 0; r < reps; r++) {
            // A/B interleaved: every repetition runs every variant, starting with a different one.
            for (int k = 0; k < kVariants; k++) {
                const int v = (r + k) % kVariants;
                for (int c = 0; c < calls; c++) {
                    const int i = (r * calls + c) & (kDemands - 1);
                    const uint64_t t0 = tick_begin();
                    b.call(v, set, i);
                    const uint64_t dt = tick_end() - t0;
                    samples[c] = dt > overhead ? dt - overhead : 0;
                }
                rep_medians[v].push_back((double)median(samples) / per_ns);
            }
        }
        for (int v = 0; v < kVariants; v++) {
            std::printf("time %s %s %.1f\n", set ? "sat" : "unsat", kNames[v], median(rep_medians[v]));
        }
    }
    return 0;
}

int count(const char *variant, const char *set_name, int calls) {
    Bench b;
    const int set = std::strcmp(set_name, "sat") == 0 ? 1 : 0;
    int v = -1;
    for (int k = 0; k <= kNoop; k++) {
        if (std::strcmp(variant, kNames[k]) == 0) v = k;
    }
    if (v < 0) {
        std::fprintf(stderr, "harness: unknown variant %s\n", variant);
        return 2;
    }
    for (int c = 0; c < calls; c++) b.call(v, set, c & (kDemands - 1));
    return 0;
}

// The same problem: unsaturated, PX4 airmode 1's pseudo-inverse and rotormix's constant-kappa solve
// must give the same thrusts.
int check() {
    Bench b;
    double worst = 0;
    for (int i = 0; i < kDemands; i++) {
        b.call(kPx4Am1, 0, i);
        b.call(kRmConst, 0, i);
        for (int r = 0; r < 4; r++) worst = std::max(worst, (double)std::fabs(b.am1.getActuatorSetpoint()(r) - b.out.thrusts[r]));
    }
    std::printf("check: PX4 airmode 1 and rotormix (constant kappa) thrusts differ by at most %.2e N on the unsaturated set\n", worst);
    return worst < 1e-4 ? 0 : 1;
}

}  // namespace

int main(int argc, char **argv) {
    if (argc >= 2 && std::strcmp(argv[1], "time") == 0) {
        return time_all(argc > 2 ? std::atoi(argv[2]) : 1000, argc > 3 ? std::atoi(argv[3]) : 1000);
    }
    if (argc == 5 && std::strcmp(argv[1], "count") == 0) return count(argv[2], argv[3], std::atoi(argv[4]));
    if (argc == 2 && std::strcmp(argv[1], "check") == 0) return check();
    std::fprintf(stderr, "usage: harness time [reps] [calls] | count <variant> <unsat|sat> <calls> | check\n");
    return 2;
}
