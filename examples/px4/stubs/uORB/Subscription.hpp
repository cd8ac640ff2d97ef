// MINIMAL STAND-IN for PX4's uORB::Subscription (see px4_platform_common/module.h).
#pragma once
#include <uORB/uORB.h>
namespace uORB {
class Subscription {
public:
    explicit Subscription(const orb_metadata *meta) : _meta(meta) {}
    template <class T>
    bool update(T *dst) {
        (void)dst;
        return false;
    }

private:
    const orb_metadata *_meta;
};
} // namespace uORB
