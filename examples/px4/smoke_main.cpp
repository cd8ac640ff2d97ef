// Host smoke test of the sketch against the stand-in headers: starts the module (which builds and
// validates the whole rotormix configuration through the C API) and runs one work-queue cycle.
// Not PX4: no scheduler, no uORB data.
#include <stdio.h>

extern "C" int rotormix_rate_control_main(int argc, char *argv[]);

int main() {
    char name[] = "rotormix_rate_control";
    char start[] = "start";
    char *argv[] = {name, start, nullptr};
    const int rc = rotormix_rate_control_main(2, argv);
    printf("px4 sketch: module start %s\n", rc == 0 ? "ok" : "FAILED");
    return rc == 0 ? 0 : 1;
}
