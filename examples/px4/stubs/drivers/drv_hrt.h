// MINIMAL STAND-IN for PX4's drivers/drv_hrt.h (see px4_platform_common/module.h).
#pragma once
#include <stdint.h>
typedef uint64_t hrt_abstime;
inline hrt_abstime hrt_absolute_time() { return 0; }
