// MINIMAL STAND-IN for PX4's uORB::Publication (see px4_platform_common/module.h).
#pragma once
#include <uORB/uORB.h>
namespace uORB {
template <class T>
class Publication {
public:
    explicit Publication(const orb_metadata *meta) : _meta(meta) {}
    bool publish(const T &data) {
        _last = data;
        return true;
    }

private:
    const orb_metadata *_meta;
    T _last{};
};
} // namespace uORB
