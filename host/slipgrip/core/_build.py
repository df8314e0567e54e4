"""cffi builder for slipgrip._core: the whole of core_c plus host-only benchmark loops.

Run by setuptools at ``pip install`` time (see setup.py). The cdef is the set of core_c public headers
with preprocessor lines removed, so the Python binding can never drift from the C declarations.
"""
from __future__ import annotations

import pathlib

import cffi

ROOT = pathlib.Path(__file__).resolve().parents[3]
INCLUDE = ROOT / "core_c" / "include"
# Public headers in dependency order; sgmath.h is internal (static inline helpers only).
HEADERS = ["common.h", "force_pi.h", "setpoint.h", "foc.h", "encoder.h", "velsense.h", "hal.h", "board.h",
           "crc.h", "proto.h", "params.h", "device.h", "gripper_app.h", "paw3205.h", "velsense_app.h"]
CSRC = ROOT / "host" / "csrc"
# host-only C (never in firmware): benchmark loops and the simulated boards
HOST_MODULES = ["sg_bench", "slip", "sim_board", "sim_motor", "sim_gripper", "sim_paw3205", "sim_velsense", "sim_netft",
                "sim_pump", "plant_friction", "plant_object", "plant_gripper", "servo", "servo_lockstep"]
HOST_HEADERS = [CSRC / f"{m}.h" for m in HOST_MODULES]
WARNINGS = ["-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wconversion", "-Wshadow"]


def _cdef_text(path: pathlib.Path) -> str:
    """The header without preprocessor lines and without its `extern "C"` guard blocks."""
    out, in_cplusplus = [], False
    for line in path.read_text().splitlines():
        stripped = line.strip()
        if stripped.startswith("#ifdef __cplusplus"):
            in_cplusplus = True
        elif in_cplusplus:
            in_cplusplus = not stripped.startswith("#endif")
        elif not stripped.startswith("#"):
            out.append(line)
    return "\n".join(out)


def _relative(path: pathlib.Path) -> str:
    # setuptools wants source paths relative to the project root, where it runs the build
    return str(path.relative_to(ROOT))


ffibuilder = cffi.FFI()
ffibuilder.cdef("\n".join(_cdef_text(INCLUDE / "sg" / h) for h in HEADERS))
ffibuilder.cdef("\n".join(_cdef_text(h) for h in HOST_HEADERS))
ffibuilder.set_source(
    "slipgrip._core",
    "\n".join(f'#include "sg/{h}"' for h in HEADERS) + "".join(f'\n#include "{m}.h"' for m in HOST_MODULES),
    sources=[_relative(p) for p in sorted((ROOT / "core_c" / "src").glob("*.c"))]
    + [_relative(CSRC / f"{m}.c") for m in HOST_MODULES],
    include_dirs=[_relative(INCLUDE), _relative(CSRC)],
    extra_compile_args=["-std=c99", "-O2"] + WARNINGS,
    libraries=["m", "pthread"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
