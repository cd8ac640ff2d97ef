//! The bare minimum to run on QEMU's `netduinoplus2` (Cortex-M4F): vector table, reset handler that
//! enables the FPU and initializes RAM, ARM semihosting for output and exit, and SysTick as the
//! clock. No crates beyond `core`.

use core::arch::{asm, global_asm};
use core::fmt::{self, Write};

global_asm!(
    r#"
    .section .vectors, "a"
    .global __vectors
__vectors:
    .word _stack_top
    .word reset_handler
    .rept 14
    .word fault_handler
    .endr

    .section .text.reset_handler, "ax"
    .thumb_func
    .global reset_handler
reset_handler:
    /* CPACR: full access to CP10 and CP11 (the FPU) before any floating-point instruction. */
    ldr r0, =0xE000ED88
    ldr r1, [r0]
    orr r1, r1, #(0xF << 20)
    str r1, [r0]
    dsb
    isb
    ldr r0, =_sdata
    ldr r1, =_edata
    ldr r2, =_sidata
1:  cmp r0, r1
    bhs 2f
    ldr r3, [r2], #4
    str r3, [r0], #4
    b 1b
2:  ldr r0, =_sbss
    ldr r1, =_ebss
    movs r2, #0
3:  cmp r0, r1
    bhs 4f
    str r2, [r0], #4
    b 3b
4:  bl m4_main
    b .

    .thumb_func
    .global fault_handler
fault_handler:
    movs r0, #0x18
    ldr r1, =0x20024
    bkpt 0xab
    b .
"#
);

/// One semihosting call (`bkpt 0xab`).
unsafe fn semihost(op: u32, arg: u32) -> u32 {
    let r: u32;
    unsafe { asm!("bkpt 0xab", inout("r0") op => r, in("r1") arg, options(nostack)) };
    r
}

/// Ends the emulation: exit status 0 when `ok`, 1 otherwise (SYS_EXIT, ADP_Stopped_*).
pub fn exit(ok: bool) -> ! {
    let reason = if ok { 0x20026 } else { 0x20024 };
    unsafe { semihost(0x18, reason) };
    loop {
        // Not reached under QEMU; on hardware without a debugger, sleep.
        unsafe { asm!("wfi", options(nomem, nostack)) };
    }
}

/// A line buffer printed with SYS_WRITE0.
pub struct Line {
    buf: [u8; 200],
    len: usize,
}

impl Line {
    /// An empty line.
    pub const fn new() -> Self {
        Self { buf: [0; 200], len: 0 }
    }

    /// Prints the line (with a newline) to the host's stdout.
    pub fn flush(&mut self) {
        let _ = self.write_str("\n");
        let end = self.len.min(self.buf.len() - 1);
        if let Some(b) = self.buf.get_mut(end) {
            *b = 0;
        }
        unsafe { semihost(0x04, self.buf.as_ptr() as u32) };
        self.len = 0;
    }
}

impl Write for Line {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        for &b in s.as_bytes() {
            if self.len + 1 < self.buf.len() {
                if let Some(slot) = self.buf.get_mut(self.len) {
                    *slot = b;
                }
                self.len += 1;
            }
        }
        Ok(())
    }
}

/// Prints formatted text as one line.
#[macro_export]
macro_rules! println {
    ($($arg:tt)*) => {{
        let mut line = $crate::rt::Line::new();
        let _ = core::fmt::Write::write_fmt(&mut line, format_args!($($arg)*));
        line.flush();
    }};
}

const SYST_CSR: *mut u32 = 0xE000_E010 as *mut u32;
const SYST_RVR: *mut u32 = 0xE000_E014 as *mut u32;
const SYST_CVR: *mut u32 = 0xE000_E018 as *mut u32;

/// Starts SysTick free-running on the processor clock (24-bit down-counter).
pub fn systick_start() {
    unsafe {
        SYST_RVR.write_volatile(0x00FF_FFFF);
        SYST_CVR.write_volatile(0);
        SYST_CSR.write_volatile(0b101);
    }
}

/// The SysTick counter (counts down).
#[inline(always)]
pub fn systick() -> u32 {
    unsafe { SYST_CVR.read_volatile() }
}

/// SysTick ticks from `start` to `end` (one wrap at most).
pub fn elapsed(start: u32, end: u32) -> u32 {
    start.wrapping_sub(end) & 0x00FF_FFFF
}

/// Runs a loop of exactly `2 n` instructions (`subs`, `bne`).
#[inline(never)]
pub fn known_loop(n: u32) {
    unsafe { asm!("1:", "subs {0}, {0}, #1", "bne 1b", inout(reg) n => _, options(nostack, nomem)) };
}
