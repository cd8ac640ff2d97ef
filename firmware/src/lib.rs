//! The firmware static library: every `rotormix_*` function of the core's C ABI
//! ([`rotormix::ffi`], declared by `include/rotormix.h`) in a freestanding `no_std` archive, with
//! the `#[panic_handler]` a `no_std` static library needs.
//!
//! The handler calls `rotormix_panic_is_reachable`, a symbol that is deliberately defined nowhere:
//! if any panic path survives optimisation in the code reachable from the exported functions,
//! linking the archive fails with an undefined reference to it. This is the panic check of
//! `scripts/ffi-check.sh`. A firmware that links the archive successfully has no reachable panic.
#![no_std]

pub use rotormix::ffi::*;

extern "C" {
    /// The archive references this symbol if, and only if, a panic path survived optimisation. It
    /// is defined nowhere, so such an archive fails to link: the proof that the firmware library
    /// cannot panic. Never define it.
    fn rotormix_panic_is_reachable() -> !;
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    // SAFETY: never linked; reaching this is a link-time error, not a run-time one.
    unsafe { rotormix_panic_is_reachable() }
}
