"""The exported C compiled with the system compiler and driven through ctypes in closed loop with the run's plant."""

import ctypes
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from fpid.export.c_header import STATE_FIELDS
from fpid.problem.problem import Problem

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-ffp-contract=off")
REAL_TYPES = {"double": ctypes.c_double, "single": ctypes.c_float}


def compiler() -> str | None:
    """The C compiler ($CC, else cc) on PATH, or None."""
    return shutil.which(os.environ.get("CC", "cc"))


def compile_command(sources, output: Path, flags=STRICT_FLAGS) -> list[str]:
    """cc FLAGS -fPIC -shared -o output sources, as a list."""
    return [compiler() or "cc", *flags, "-fPIC", "-shared", "-o", str(output), *map(str, sources)]


FILE_SCOPE = re.compile(r"^(?:static const \w+ (\w+)|static \w+ (\w+)\(|typedef \w+ (\w+);|\} (\w+);)", re.M)


def file_scope_names(text: str) -> list[str]:
    """The names an exported NAME.c defines at file scope (static constants and functions, its typedefs)."""
    return sorted({name for match in FILE_SCOPE.finditer(text) for name in match.groups() if name})


def compile_unity(directory: Path, output: Path, flags=STRICT_FLAGS, parts: int = 2) -> list[Path]:
    """Shared libraries of every exported NAME.c in directory, in `parts` translation units compiled at once.

    Each file is included unchanged; its file-scope names are renamed around the #include with macros, so
    many controllers share a unit without clashing. Returns the libraries (output with a part number).
    """
    directory, output = Path(directory), Path(output)
    sources = sorted(path for path in directory.glob("*.c") if not path.name.startswith("unity"))
    jobs = []
    for part in range(min(parts, len(sources))):
        lines = []
        for path in sources[part::parts]:
            names = file_scope_names(path.read_text())
            lines += [f"#define {name} {path.stem}__{name}" for name in names]
            lines.append(f'#include "{path.name}"')
            lines += [f"#undef {name}" for name in names]
        unity = directory / f"unity_{part}.c"
        unity.write_text("\n".join(lines) + "\n")
        library = output.with_name(f"{output.stem}_{part}{output.suffix}")
        command = compile_command([unity], library, flags)
        jobs.append((library, command, subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                                        text=True)))
    for _, command, process in jobs:
        out, err = process.communicate()
        if process.returncode != 0:
            raise subprocess.CalledProcessError(process.returncode, command, out, err)
    return [library for library, _, _ in jobs]


def state_type(precision: str):
    """The ctypes mirror of NAME_state (c_header.STATE_FIELDS, then int running and int fault)."""
    fields = [(name, REAL_TYPES[precision]) for name, _ in STATE_FIELDS]
    fields += [("running", ctypes.c_int), ("fault", ctypes.c_int)]
    return type(f"State_{precision}", (ctypes.Structure,), {"_fields_": fields})


class Controller:
    """One exported controller in a loaded library: init, reset and step through ctypes."""

    def __init__(self, library: ctypes.CDLL, prefix: str, precision: str):
        real = REAL_TYPES[precision]
        self.state = state_type(precision)()
        self._pointer = ctypes.byref(self.state)
        self._step = getattr(library, f"{prefix}_step")
        self._step.argtypes = [ctypes.POINTER(type(self.state)), real, real]
        self._step.restype = real
        self._reset = getattr(library, f"{prefix}_reset")
        self._reset.argtypes = [ctypes.POINTER(type(self.state))]
        getattr(library, f"{prefix}_init")(self._pointer)

    def reset(self) -> None:
        """Back to rest."""
        self._reset(self._pointer)

    def step(self, reference: float, measurement: float) -> float:
        """u (rudder units) for reference and measurement (m)."""
        return self._step(self._pointer, reference, measurement)


def closed_loop(controller: Controller, problem: Problem, noisy: bool = False) -> dict[str, np.ndarray]:
    """The controller on problem's own condition: z = C x, u = step(r, z), x' = B (u + d) + A x (kernel order).

    noisy: the controller measures z + n with the problem's sensor noise n (m); else z.
    Returns t, r, z, ec, u, kp, ki, kd (s, m, m, m/s, rudder units, gains) up to the first fault (as the kernel's
    trace stops at a divergence) and `samples`, the number of steps before it.
    """
    A, B, C = (problem.stacked.A[0].tolist(), problem.stacked.B[0].tolist(), problem.stacked.C[0].tolist())
    reference = problem.stacked.references[0].tolist()
    disturbance = problem.stacked.disturbances[0].tolist()
    noise = problem.noise.tolist() if noisy else [0.0] * len(reference)
    dt = problem.settings.sim.dt
    n_states, n_samples = len(C), len(reference)
    x = [0.0] * n_states
    rows = []
    state = controller.state
    controller.reset()
    for k in range(n_samples):
        z = 0.0
        for i in range(n_states):
            z += C[i] * x[i]
        u = controller.step(reference[k], z + noise[k] if noisy else z)
        if state.fault:
            break
        rows.append((k * dt, reference[k], z, state.rate, u, state.gain_proportional, state.gain_integral,
                     state.gain_derivative))
        drive = u + disturbance[k]
        x_next = []
        for i in range(n_states):
            acc = B[i] * drive
            row = A[i]
            for j in range(n_states):
                acc += row[j] * x[j]
            x_next.append(acc)
        x = x_next
    columns = np.array(rows, dtype=float).reshape(-1, 8)
    result = dict(zip(("t", "r", "z", "ec", "u", "kp", "ki", "kd"), columns.T))
    result["samples"] = len(rows)
    return result


def loop_metrics(loop: dict, problem: Problem) -> dict[str, float]:
    """ITAE (m s^2), Ts (s), OS and Eu (rudder units^2 s) of a closed loop, accumulated as the kernel does."""
    dt = problem.settings.sim.dt
    reference, depth, command = loop["r"].tolist(), loop["z"].tolist(), loop["u"].tolist()
    n_samples = len(problem.stacked.references[0])
    final = float(problem.stacked.references[0][-1])
    scale = abs(final) if final != 0.0 else 1.0
    band = problem.settings.fitness.settling_band * scale
    direction = 1.0 if final >= 0.0 else -1.0
    itae = energy = peak = weighted_previous = error_outside = error_after = 0.0
    last_outside = -1
    for k in range(len(reference)):
        size = abs(reference[k] - depth[k])
        weighted = k * dt * size
        if k > 0:
            itae += 0.5 * dt * (weighted + weighted_previous)
        weighted_previous = weighted
        if k > 0 and k == last_outside + 1:
            error_after = size
        if size > band:
            last_outside, error_outside = k, size
        peak = max(peak, direction * (depth[k] - final))
        if k < n_samples - 1:
            energy += command[k] * command[k] * dt
    if len(reference) < n_samples or last_outside == n_samples - 1:
        settling = (n_samples - 1) * dt
    elif last_outside < 0:
        settling = 0.0
    else:
        settling = (last_outside + (error_outside - band) / (error_outside - error_after)) * dt
    return {"ITAE": itae, "Ts": settling, "OS": max(0.0, peak) / scale, "Eu": energy}
