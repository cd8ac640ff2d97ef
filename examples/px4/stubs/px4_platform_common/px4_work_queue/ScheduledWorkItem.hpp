// MINIMAL STAND-IN for PX4's ScheduledWorkItem (see module.h).
#pragma once
#include <drivers/drv_hrt.h>

namespace px4 {
struct wq_config_t {
    const char *name;
};
namespace wq_configurations {
static constexpr wq_config_t rate_ctrl{"wq:rate_ctrl"};
}
class WorkItem {
public:
    virtual ~WorkItem() = default;
    virtual void Run() = 0;
    void ScheduleNow() { Run(); }
};
class ScheduledWorkItem : public WorkItem {
public:
    ScheduledWorkItem(const char *name, const wq_config_t &config) : _name(name), _config(config) {}

private:
    const char *_name;
    wq_config_t _config;
};
} // namespace px4
