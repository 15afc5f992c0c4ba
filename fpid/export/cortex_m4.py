"""Cortex-M4 figures: the export cross-compiled (Thumb-2, FPv4-SP), its size (bytes), instructions under qemu."""

import re
import shutil
import subprocess
from collections import Counter
from collections.abc import Callable
from pathlib import Path

from fpid.export.harness import read_vectors
from fpid.export.literals import hexadecimal

TOOLCHAIN = "arm-none-eabi-gcc"
M4_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
STRICT = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-ffp-contract=off")
CLOCK_HZ = 100e6  # the 100 MHz Cortex-M4
FLAT_CPI = 1.25  # assumed cycles per instruction for the simple estimate (zero-wait-state memory)
WINDOW = (1000, 500)  # counted samples: first, count (paper: t = 1.0..1.5 s, the step, saturation and transient)
TRACE_CHUNK = 1 << 18  # trace lines between two progress calls
QEMU_CPU = "max"  # qemu-arm 7.2's user mode aborts on M-profile CPUs; "max" runs the same Thumb-2/VFP binary

DRIVER = r"""
#include "@PREFIX@.h"

#define COUNT @COUNT@
#define FIRST @FIRST@

static const @REAL@ REFERENCE[COUNT] = {@REFERENCE@}; /* in the build's precision: no conversion in the window */
static const @REAL@ MEASUREMENT[COUNT] = {@MEASUREMENT@};
static const double EXPECTED[COUNT] = {@EXPECTED@};

void window_begin(void) __attribute__((noinline));
void window_end(void) __attribute__((noinline));
void window_begin(void) { __asm__ volatile(""); }
void window_end(void) { __asm__ volatile(""); }

static void leave(int status)
{
    register int r0 __asm__("r0") = status;
    register int r7 __asm__("r7") = 1; /* Linux exit: qemu-arm user mode */
    __asm__ volatile("svc 0" : : "r"(r0), "r"(r7));
}

void _start(void)
{
    @PREFIX@_state state;
    int k;
    int mismatches = 0;
    @PREFIX@_init(&state);
    for (k = 0; k < COUNT; ++k) {
        @REAL@ u;
        double difference;
        if (k >= FIRST) {
            window_begin(); /* qemu's trace counts the instructions between the two markers: the step alone */
        }
        u = @PREFIX@_step(&state, REFERENCE[k], MEASUREMENT[k]);
        if (k >= FIRST) {
            window_end();
        }
        difference = (double)u - EXPECTED[k];
        if (@EXACT@ ? !((double)u == EXPECTED[k]) : (difference > @TOLERANCE@ || difference < -@TOLERANCE@)) {
            ++mismatches;
        }
    }
    leave(mismatches > 255 ? 255 : mismatches);
}
"""

MATH_SHIM = "#ifndef MATH_H\n#define MATH_H\ndouble fabs(double);\nfloat fabsf(float);\n#endif\n"


def available() -> bool:
    """True with the cross compiler and qemu-arm on PATH."""
    return shutil.which(TOOLCHAIN) is not None and shutil.which("qemu-arm") is not None


def build(directory: Path, prefix: str, precision: str, tolerance: float) -> tuple[Path, dict]:
    """The qemu driver ELF (vectors built in) and the size (bytes) of NAME.o for the M4."""
    work = directory / "cost" / "m4"
    (work / "include").mkdir(parents=True, exist_ok=True)
    (work / "include" / "math.h").write_text(MATH_SHIM)  # the declarations only: fabs is a builtin, no libm
    vectors = read_vectors(directory / "test_vectors.csv")
    first, count = WINDOW
    count = min(first + count, len(vectors))
    first = min(first, count - 1)
    rows = vectors.iloc[:count]

    def array(values, precision=precision):
        return ", ".join(hexadecimal(v, precision) for v in values)

    driver = (DRIVER.replace("@PREFIX@", prefix).replace("@REAL@", "double" if precision == "double" else "float")
              .replace("@COUNT@", str(count)).replace("@FIRST@", str(first))
              .replace("@REFERENCE@", array(rows.reference)).replace("@MEASUREMENT@", array(rows.measurement))
              .replace("@EXPECTED@", array(rows.u, "double")).replace("@EXACT@", "1" if precision == "double" else "0")
              .replace("@TOLERANCE@", hexadecimal(max(tolerance, 0.0), "double")))
    (work / "driver.c").write_text(driver)
    common = [TOOLCHAIN, *STRICT, *M4_FLAGS, f"-I{work / 'include'}", f"-I{directory}"]
    obj = work / f"{prefix}.o"
    run([*common, "-c", "-o", obj, directory / f"{prefix}.c"])
    size = subprocess.run(["arm-none-eabi-size", str(obj)], capture_output=True, text=True).stdout.splitlines()[1]
    text, data, bss = (int(v) for v in size.split()[:3])
    undefined = subprocess.run(["arm-none-eabi-nm", "-u", str(obj)], capture_output=True, text=True).stdout.split()
    elf = work / "driver.elf"
    run([TOOLCHAIN, "-std=gnu99", "-O2", "-ffp-contract=off", *M4_FLAGS, f"-I{work / 'include'}",
         f"-I{directory}", "-nostdlib", "-nostartfiles", "-static", "-e", "_start", "-o", elf, work / "driver.c",
         obj, "-lgcc"])
    return elf, {"text": text, "data": data, "bss": bss, "needs": [u for u in undefined if u != "U"]}


def run(command) -> subprocess.CompletedProcess:
    """A command, captured; CalledProcessError with its output on failure."""
    result = subprocess.run([str(part) for part in command], capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, command))}: exit {result.returncode}\n{result.stderr[-3000:]}")
    return result


INSTRUCTION = re.compile(r"^\s*([0-9a-f]+):\s+((?:[0-9a-f]{4} ?){1,2})\s+(\S+)\s*(.*)$")


def disassembly(elf: Path) -> dict[int, tuple[str, str, int]]:
    """address -> (mnemonic, operands, size in bytes) of every instruction of the ELF."""
    listing = run(["arm-none-eabi-objdump", "-d", elf]).stdout
    table = {}
    for line in listing.splitlines():
        match = INSTRUCTION.match(line)
        if match:
            size = 2 * len(match.group(2).split())
            table[int(match.group(1), 16)] = (match.group(3), match.group(4), size)
    return table


def registers(operands: str) -> int:
    """Registers in a {list} (ranges counted), for load/store-multiple timing."""
    inside = operands[operands.find("{") + 1: operands.find("}")]
    total = 0
    for part in filter(None, (p.strip() for p in inside.split(","))):
        if "-" in part:
            low, high = (int(re.sub(r"\D", "", side)) for side in part.split("-"))
            total += high - low + 1
        else:
            total += 1
    return max(total, 1)


def cycles(mnemonic: str, operands: str, taken: bool) -> int:
    """Estimated M4 cycles of one executed instruction (ARM Cortex-M4 TRM timings, simplified; an estimate)."""
    name = mnemonic.split(".")[0]
    cost = 1
    if name in ("vdiv", "vsqrt"):
        cost = 14
    elif name in ("udiv", "sdiv"):
        cost = 6  # 2..12, data dependent
    elif name in ("ldrd", "strd"):
        cost = 3
    elif name.startswith(("push", "pop", "ldm", "stm", "vpush", "vpop", "vldm", "vstm")):
        cost = 1 + registers(operands) * (2 if name.startswith("v") and "d" in operands else 1)
    elif name.startswith(("ldr", "str", "vldr", "vstr")):
        cost = 2
    if taken:
        cost += 2  # pipeline refill of a taken branch (1..3)
    return cost


def count(elf: Path, traced: Callable[[int], None] = lambda lines: None) -> tuple[int, Counter, Counter, int, int]:
    """Run the driver under qemu-arm, one instruction per trace line, and count what runs between the markers.

    traced(n) is called after every TRACE_CHUNK trace lines (a progress bar). Returns the exit status, instructions
    and entries (calls) per symbol, estimated cycles and the steps counted.
    """
    table = disassembly(elf)
    process = subprocess.Popen(["qemu-arm", "-cpu", QEMU_CPU, "-singlestep", "-d", "exec,nochain", str(elf)],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, bufsize=1 << 20)
    symbols, entries, cycle_total, steps = Counter(), Counter(), 0, 0
    counting, previous, previous_symbol = False, None, None
    for number, line in enumerate(process.stderr, 1):
        if number % TRACE_CHUNK == 0:
            traced(TRACE_CHUNK)
        if not line.startswith("Trace"):
            continue
        fields = line.split("[", 1)[1].split("]", 1)
        pc = int(fields[0].split("/")[1], 16)
        symbol = fields[1].strip()
        if symbol in ("window_begin", "window_end"):
            if counting and symbol == "window_end":
                steps += 1
                if previous is not None:  # the step's last instruction (its return)
                    mnemonic, operands, _ = table.get(previous, ("nop", "", 2))
                    cycle_total += cycles(mnemonic, operands, True)
            counting, previous, previous_symbol = symbol == "window_begin", None, None
            continue
        if counting:
            if previous is not None:
                mnemonic, operands, size = table.get(previous, ("nop", "", 2))
                cycle_total += cycles(mnemonic, operands, pc != previous + size)
            symbols[symbol] += 1
            if symbol != previous_symbol:
                entries[symbol] += 1
            previous, previous_symbol = pc, symbol
    status = process.wait()
    return status, symbols, entries, cycle_total, steps


def estimate(directory: Path, prefix: str, precision: str,
             traced: Callable[[int], None] = lambda lines: None) -> dict | None:
    """Size, instructions per step and the time per step at 100 MHz (two estimates), or None without the tools."""
    if not available():
        return None
    header = (directory / "main.c").read_text()
    tolerance = float.fromhex(re.search(r"#define TOLERANCE \((\S+)\)", header).group(1))
    elf, size = build(directory, prefix, precision, tolerance)
    status, symbols, entries, cycle_total, steps = count(elf, traced)
    steps = max(steps, 1)
    instructions = sum(symbols.values())
    soft = sum(n for name, n in symbols.items() if name.startswith("__"))
    return {
        "object_size": size, "vectors_match_on_m4_code": status == 0, "steps_counted": steps,
        "instructions_per_step": instructions / steps, "soft_float_share": soft / instructions if instructions else 0.0,
        "by_symbol_per_step": {name: {"instructions": n / steps, "entries": entries[name] / steps}
                               for name, n in symbols.most_common(14)},
        "us_per_step_flat_cpi": instructions / steps * FLAT_CPI / CLOCK_HZ * 1e6,
        "cycles_per_step_model": cycle_total / steps,
        "us_per_step_model": cycle_total / steps / CLOCK_HZ * 1e6,
    }
