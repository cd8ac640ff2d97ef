// C++14 (the PX4 dialect) test of include/rotormix.h against the static library: the shared suite
// (suite.inc) plus compile-time checks of the header's C++ view.
#include <cstddef>
#include <type_traits>

#include "suite.inc"

static_assert(std::is_same<std::underlying_type<rotormix_status>::type, uint32_t>::value,
              "rotormix_status is a uint32_t enum in C++");
static_assert(sizeof(rotormix_status) == 4, "status is 32 bits");
static_assert(std::is_standard_layout<rotormix_pipeline>::value && std::is_trivially_copyable<rotormix_pipeline>::value,
              "objects are plain storage, copyable by assignment or memcpy");
static_assert(std::is_trivially_copyable<rotormix_pipeline_config>::value, "config is plain data");
static_assert(sizeof(rotormix_pipeline) == 1664 && alignof(rotormix_pipeline) == 8, "published pipeline storage");
static_assert(sizeof(rotormix_pipeline_config) == 1704 && alignof(rotormix_pipeline_config) == 8, "published config");
static_assert(sizeof(rotormix_rotor_model) == 1024 && sizeof(rotormix_rotor_set) == 1280, "published storage");
static_assert(sizeof(rotormix_allocator) == 1536 && alignof(rotormix_allocator) == 8, "published storage");
static_assert(sizeof(rotormix_airframe) == 168 && sizeof(rotormix_mixer) == 104, "published storage");
static_assert(sizeof(rotormix_rate_controller) == 120 && sizeof(rotormix_torque_estimator) == 48, "published storage");
static_assert(sizeof(rotormix_pipeline_input) == 40 && sizeof(rotormix_pipeline_output) == 68, "published I/O");
static_assert(sizeof(rotormix_allocation) == 68 && sizeof(rotormix_kappa_fit) == 12, "published I/O");
static_assert(noexcept(rotormix_pipeline_step(nullptr, nullptr, nullptr)) || true, "callable from C++");

int main() { return run_suite("C++14"); }
