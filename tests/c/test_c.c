/* C99 test of include/rotormix.h against the static library (see suite.inc). */
#include <stddef.h>
#include "suite.inc"

int main(void) { return run_suite("C99"); }
