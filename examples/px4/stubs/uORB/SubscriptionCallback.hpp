// MINIMAL STAND-IN for PX4's uORB::SubscriptionCallbackWorkItem (see px4_platform_common/module.h).
#pragma once
#include <px4_platform_common/px4_work_queue/ScheduledWorkItem.hpp>
#include <uORB/Subscription.hpp>
namespace uORB {
class SubscriptionCallbackWorkItem : public Subscription {
public:
    SubscriptionCallbackWorkItem(px4::WorkItem *item, const orb_metadata *meta) : Subscription(meta), _item(item) {}
    bool registerCallback() { return true; }
    void unregisterCallback() {}

private:
    px4::WorkItem *_item;
};
} // namespace uORB
