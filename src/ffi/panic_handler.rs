//! The `#[panic_handler]` of the firmware static library (feature `panic-handler`, no `std`).
//!
//! It calls `rotormix_panic_is_reachable`, a symbol that is deliberately defined nowhere: if any
//! panic path survives optimisation in the code reachable from the exported functions, linking the
//! archive fails with an undefined reference to it. This is the panic check of
//! `scripts/ffi-check.sh`. A firmware that links the archive successfully has no reachable panic.

extern "C" {
    /// Firmware builds (feature `panic-handler`) only: the archive references this symbol if, and
    /// only if, a panic path survived optimisation. It is defined nowhere, so such an archive fails
    /// to link: the proof that the firmware library cannot panic. Never define it.
    fn rotormix_panic_is_reachable() -> !;
}

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo<'_>) -> ! {
    // SAFETY: never linked; reaching this is a link-time error, not a run-time one.
    unsafe { rotormix_panic_is_reachable() }
}
