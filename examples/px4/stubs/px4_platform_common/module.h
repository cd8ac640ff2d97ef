// MINIMAL STAND-IN for PX4's px4_platform_common/module.h: only what the rotormix sketch uses,
// so that it compiles outside a PX4 tree. Not PX4 code; signatures simplified.
#pragma once
#include <atomic>
#include <math.h>
#include <stdio.h>

#define MODULE_NAME "rotormix_rate_control"
#define __EXPORT __attribute__((visibility("default")))
#define PX4_OK 0
#define PX4_ERROR (-1)
#define PX4_ERR(...) (fprintf(stderr, __VA_ARGS__), fputc('\n', stderr))
#define PX4_WARN(...) (fprintf(stderr, __VA_ARGS__), fputc('\n', stderr))
#define PRINT_MODULE_DESCRIPTION(text) ((void)(text))

static constexpr int task_id_is_work_queue = -2;

template <class T>
class ModuleBase {
public:
    virtual ~ModuleBase() = default;
    static int main(int argc, char *argv[]) { return T::task_spawn(argc, argv); }
    bool should_exit() const { return _should_exit.load(); }
    void exit_and_cleanup() { _object.store(nullptr); }

protected:
    static std::atomic<T *> _object;
    static int _task_id;

private:
    std::atomic<bool> _should_exit{false};
};

template <class T>
std::atomic<T *> ModuleBase<T>::_object{nullptr};
template <class T>
int ModuleBase<T>::_task_id = -1;
