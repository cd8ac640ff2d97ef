// MINIMAL STAND-IN for PX4's uORB (see px4_platform_common/module.h). Real uORB generates these
// from msg/*.msg; ORB_ID names a topic.
#pragma once
#include <string.h>
struct orb_metadata {
    const char *o_name;
    unsigned o_size;
};
#define ORB_ID(name) (&__orb_##name)
#define ORB_DECLARE(name, type) static const orb_metadata __orb_##name = {#name, sizeof(type)}
