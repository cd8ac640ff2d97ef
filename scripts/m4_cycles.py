#!/usr/bin/env python3
"""Cortex-M4F cycle estimate from a single-stepped QEMU execution trace of the m4 firmware.

    m4_cycles.py <firmware.elf> <trace>   (trace: `qemu-system-arm -singlestep -d exec,nochain -D <trace>`,
                                           a file or a FIFO; read as a stream)

The firmware (built with feature `trace`) runs each kernel over its 256-entry table once between
calls of `trace_begin` and `trace_end`, in the order of KERNELS below. Every executed instruction
of a region is looked up in the ELF's disassembly (llvm-objdump) and charged the cycles the ARM
Cortex-M4 Technical Reference Manual (r0p1, section 3.3.1 "Cortex-M4 instructions", and section
7.2.3, FPU instruction timings) gives for it; a branch counts as taken when the next traced PC is
not the next instruction. Two bounds are printed per kernel:

  low:  pipeline refill P = 1 cycle, neighbouring loads/stores pipelined (1 cycle each), IT folded,
        SDIV/UDIV 2 cycles;
  high: P = 3 cycles, every LDR/STR/VLDR/VSTR 2 cycles, IT 1 cycle, SDIV/UDIV 12 cycles.

Both assume zero wait states (STM32F405 at 168 MHz runs its flash with 5 wait states behind the
ART accelerator's prefetch and instruction cache, which hides them for loops that fit) and no
interrupts. The no-op region (the same loop without a kernel) is subtracted from each region.
"""
import os
import re
import subprocess
import sys

KERNELS = [
    "noop",
    "pipeline/step/hover",
    "algorithm1/mix3_and_saturation/hover",
    "pipeline/step/aggressive",
    "algorithm1/mix3_and_saturation/aggressive",
    "mixer/one_shot",
    "pipeline/step/fig9",
    "algorithm1/mix3_and_saturation/fig9",
    "hotpath/rust/const/unsat",
    "hotpath/rust/const/sat",
    "hotpath/rust/kappa/unsat",
    "hotpath/rust/kappa/sat",
]
CALLS = 256
MHZ = 168.0

LINE = re.compile(r"^\s*([0-9a-f]+):\s+((?:[0-9a-f]{2} )+)\s*(\S+)\s*(.*)$")
SYMBOL = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
TRACE_PC = re.compile(r"\[[0-9a-f]+/([0-9a-f]+)/")

ALU = set(
    "adc adcs add adds addw adr and ands asr asrs bfc bfi bic bics clz cmn cmp eor eors lsl lsls lsr lsrs "
    "mov movs movw movt mvn mvns neg negs nop orn orr orrs rbit rev rev16 revsh ror rors rrx rsb rsbs sbc sbcs "
    "sbfx sub subs subw sxtb sxth teq tst ubfx uxtb uxth uxtab uxtah sxtab sxtah mul muls mla mls smull umull "
    "smlal umlal usat ssat sel qadd qsub uadd8 usub8".split()
)
FPU_1 = set("vabs vneg vadd vsub vmul vnmul vcmp vcmpe vcvt vcvtr vmov vmrs vmsr".split())
FPU_3 = set("vmla vmls vnmla vnmls vfma vfms vfnma vfnms".split())
FPU_14 = set("vdiv vsqrt".split())
BRANCH = set("b bl blx bx cbz cbnz".split())


def base(mnemonic):
    """`vadd.f32` -> `vadd`, `bne.w` -> `b`, `ldrb.w` -> `ldrb`, `addeq` -> `add` (conditional)."""
    m = mnemonic.split(".")[0]
    if m in ALU or m in BRANCH or m in FPU_1 or m in FPU_3 or m in FPU_14:
        return m
    for cc in ("eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al"):
        if m.endswith(cc) and len(m) > len(cc):
            stem = m[: -len(cc)]
            if stem in ("b",) or stem in ALU or stem in BRANCH or stem.startswith(("ld", "st", "v", "it")):
                return stem
    return m


def reglist_len(ops):
    inner = ops[ops.find("{") + 1 : ops.find("}")]
    n = 0
    for part in inner.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-")
            n += int(re.sub(r"\D", "", b)) - int(re.sub(r"\D", "", a)) + 1
        elif part:
            n += 1
    return max(n, 1)


def cost(mnemonic, ops, taken):
    """(low, high) cycles of one executed instruction."""
    m = base(mnemonic)
    p_lo, p_hi = 1, 3
    writes_pc = bool(re.match(r"^pc\b", ops)) or ("pc" in ops and m in ("pop", "ldm", "ldmia") and "}" in ops)
    if m in BRANCH:
        return (1 + p_lo, 1 + p_hi) if taken else (1, 1)
    if m.startswith("it"):
        return (0, 1)
    if m in ("push", "pop", "stm", "stmia", "stmdb", "ldm", "ldmia", "ldmdb", "vpush", "vpop", "vldm", "vldmia",
             "vstm", "vstmia", "vstmdb", "vldmdb"):
        n = reglist_len(ops)
        if m.startswith("v") and "d" in ops.split("}")[0]:
            n *= 2  # double registers move two words each
        extra = (p_lo, p_hi) if writes_pc else (0, 0)
        return (1 + n + extra[0], 1 + n + extra[1])
    if m in ("ldrd", "strd"):
        return (3, 3)
    if m.startswith(("ldr", "str")) or m in ("vldr", "vstr"):
        if m.startswith("ldr") and writes_pc:
            return (2 + p_lo, 2 + p_hi)
        return (1, 2)
    if m in ("tbb", "tbh"):
        return (2 + p_lo, 2 + p_hi)
    if m in ("sdiv", "udiv"):
        return (2, 12)
    if m in FPU_14:
        return (14, 14)
    if m in FPU_3:
        return (3, 3)
    if m == "vmov" and ops.count(",") >= 2:
        return (2, 2)  # two core registers <-> a double or two singles
    if m in FPU_1:
        return (1, 1)
    if m in ("mrs", "msr"):
        return (1, 2)
    if m in ("dmb", "dsb", "isb"):
        return (2, 4)
    if m in ALU:
        if m in ("mov", "add") and re.match(r"^pc\b", ops):
            return (1 + p_lo, 1 + p_hi)
        return (1, 1)
    if m == "bkpt" or m.startswith(("vsel", "vmax", "vmin")):
        return (1, 1)
    return None


def m_is_branch(mnemonic):
    return base(mnemonic) in BRANCH


def disassemble(elf):
    out = subprocess.run(["llvm-objdump", "-d", "--triple=thumbv7em-none-eabihf", elf],
                         check=True, capture_output=True, text=True).stdout
    insns, symbols = {}, {}
    for line in out.splitlines():
        s = SYMBOL.match(line)
        if s:
            symbols[s.group(2)] = int(s.group(1), 16)
            continue
        m = LINE.match(line)
        if m:
            size = len(m.group(2).split())
            insns[int(m.group(1), 16)] = (m.group(3), m.group(4).split("@")[0].strip(), size)
    return insns, symbols


# Functions no kernel calls: the setup's f64 model building (software floating point) and output.
SETUP_ONLY = re.compile(
    r"chebyshev_fit|KappaFit\$LT\$T\$GT\$5build|worst_error|libm4math|__aeabi_(d|ui2d|ul2d|i2d|f2d|uldivmod)"
    r"|float3|u64_div_rem|kappa_eq5|fmt|check_sqrt|Debug|Display|write_"
)


def dfilter(elf):
    """QEMU -dfilter ranges: the flash without the functions of SETUP_ONLY."""
    out = subprocess.run(["llvm-nm", "-S", "-n", "--defined-only", elf], check=True, capture_output=True,
                         text=True).stdout
    skip = []
    for line in out.splitlines():
        p = line.split()
        if len(p) == 4 and p[2] in "tTwW" and SETUP_ONLY.search(p[3]) and int(p[1], 16):
            skip.append((int(p[0], 16), int(p[0], 16) + int(p[1], 16)))
    ranges, start = [], 0x08000000
    for a, b in sorted(skip):
        if a > start:
            ranges.append(f"0x{start:x}..0x{a - 1:x}")
        start = max(start, b)
    ranges.append(f"0x{start:x}..0x080fffff")
    return ",".join(ranges)


def main():
    if sys.argv[1] == "--dfilter":
        print(dfilter(sys.argv[2]))
        return
    global KERNELS
    if sys.argv[1] == "--quick":
        # The firmware built with feature `quick`: the Algorithm 1 kernels of hover and fig9 only.
        KERNELS = ["noop", "algorithm1/mix3_and_saturation/hover", "algorithm1/mix3_and_saturation/fig9"]
        del sys.argv[1]
    elf, trace = sys.argv[1], sys.argv[2]
    insns, symbols = disassemble(elf)
    begin, end = symbols["trace_begin"], symbols["trace_end"]
    regions = []  # (instructions, low, high, mix) per region
    inside = False
    prev = None  # (pc, mnemonic, ops, size) of the previous traced instruction in a region
    count = lo = hi = 0
    mix = {}
    unknown = {}
    # M4_PROFILE=<file>: per-address executions and cycles of the MIX kernel's region, in address order.
    profile_file = os.environ.get("M4_PROFILE")
    profile_region = KERNELS.index(sys.argv[3]) if profile_file and len(sys.argv) > 3 else None
    profile = {}

    def charge(p, next_pc):
        nonlocal lo, hi, count
        pc, mn, ops, size = p
        taken = next_pc != pc + size
        c = cost(mn, ops, taken)
        if c is None:
            unknown[mn] = unknown.get(mn, 0) + 1
            c = (1, 1)
        lo += c[0]
        hi += c[1]
        count += 1
        key = base(mn)
        mix[key] = mix.get(key, 0) + 1
        if profile_region is not None and len(regions) == profile_region:
            e = profile.setdefault(pc, [0, 0, 0, 0])
            e[0] += 1
            e[1] += c[0]
            e[2] += c[1]
            e[3] += taken and m_is_branch(mn)

    with open(trace, "r", errors="replace") as f:
        for line in f:
            m = TRACE_PC.search(line)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if pc == begin:
                inside, prev, count, lo, hi, mix = True, None, 0, 0, 0, {}
                continue
            if not inside:
                continue
            if pc == end:
                if prev is not None:
                    charge(prev, pc)
                regions.append((count, lo, hi, mix))
                inside, prev = False, None
                continue
            if prev is not None:
                charge(prev, pc)
            i = insns.get(pc)
            prev = (pc, i[0], i[1], i[2]) if i else (pc, "?", "", 2)

    if len(regions) != len(KERNELS):
        print(f"m4_cycles: expected {len(KERNELS)} traced regions, found {len(regions)}", file=sys.stderr)
        sys.exit(1)
    n0, l0, h0, _ = regions[0]
    print(f"{'kernel (Cortex-M4F, per call)':44} {'instr':>7} {'cycles low':>11} {'cycles high':>12} {'µs @168MHz':>12}")
    for name, (n, l, h, mx) in zip(KERNELS[1:], regions[1:]):
        n, l, h = (n - n0) / CALLS, (l - l0) / CALLS, (h - h0) / CALLS
        print(f"{name:44} {n:7.0f} {l:11.0f} {h:12.0f} {l / MHZ:5.2f}–{h / MHZ:.2f}")
    if unknown:
        print("m4_cycles: charged 1 cycle to unclassified instructions:", unknown, file=sys.stderr)
    if profile_region is not None:
        names = {a: n for n, a in symbols.items()}
        with open(profile_file, "w") as out:
            out.write(f"# {KERNELS[profile_region]}: per call, executions, cycles low, high, taken; instruction\n")
            for pc in sorted(profile):
                n, l, h, t = profile[pc]
                if pc in names:
                    out.write(f"<{names[pc]}>\n")
                mn, ops, _ = insns.get(pc, ("?", "", 2))
                out.write(f"{pc:08x} {n / CALLS:6.2f} {l / CALLS:7.2f} {h / CALLS:7.2f} {t / CALLS:5.2f}  {mn} {ops}\n")
    if len(sys.argv) > 3:
        name = sys.argv[3]
        idx = KERNELS.index(name)
        mx = regions[idx][3]
        total = sum(mx.values())
        print(f"instruction mix of {name} (whole region, {total} instructions):")
        for k, v in sorted(mx.items(), key=lambda kv: -kv[1])[:25]:
            print(f"  {k:10} {v / CALLS:8.1f} per call")


if __name__ == "__main__":
    main()
