# PX4 module definition for the rotormix sketch (src/modules/rotormix_rate_control/ in a PX4 tree).
#
# The archive is built outside PX4 with the firmware command (see docs/c-api.md):
#   cargo build -p rotormix-firmware --profile firmware --target thumbv7em-none-eabihf
# and ROTORMIX_DIR points at the rotormix checkout.

set(ROTORMIX_DIR "" CACHE PATH "rotormix checkout (include/rotormix.h and the built archive)")
set(ROTORMIX_TARGET "thumbv7em-none-eabihf" CACHE STRING "Rust target the archive was built for")

add_library(rotormix STATIC IMPORTED GLOBAL)
set_target_properties(rotormix PROPERTIES
	IMPORTED_LOCATION "${ROTORMIX_DIR}/target/${ROTORMIX_TARGET}/firmware/librotormix.a"
	INTERFACE_INCLUDE_DIRECTORIES "${ROTORMIX_DIR}/include"
)

px4_add_module(
	MODULE modules__rotormix_rate_control
	MAIN rotormix_rate_control
	COMPILE_FLAGS
	SRCS
		RotormixRateControl.cpp
		RotormixRateControl.hpp
	DEPENDS
		px4_work_queue
		rotormix
)
