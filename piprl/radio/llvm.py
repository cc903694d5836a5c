"""Find an LLVM that Dr.Jit's CPU backend can use, before Sionna RT is imported."""

from __future__ import annotations

import glob
import os

from piprl.errors import InputError

# Dr.Jit's LLVM backend crashes with libLLVM 14-16 ("Cannot select ... fmaximum"); 19 is known good.
_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1", "/usr/lib/llvm-19/lib/libLLVM.so.19.1",
               "/usr/lib/aarch64-linux-gnu/libLLVM.so.19.1")


def ensure_drjit_llvm() -> str:
    """Set ``DRJIT_LIBLLVM_PATH`` to a libLLVM 19 or newer unless the user set it; return the path used.

    Raises:
        InputError: no suitable libLLVM is installed (``apt-get install libllvm19`` provides one).
    """
    chosen = os.environ.get("DRJIT_LIBLLVM_PATH")
    if chosen:
        return chosen
    found = [p for p in _CANDIDATES if os.path.exists(p)]
    found += sorted(p for p in glob.glob("/usr/lib/*/libLLVM.so.[2-9][0-9]*") if _major(p) >= 19)
    if not found:
        raise InputError("Sionna RT needs libLLVM 19 or newer for Dr.Jit's CPU backend: run "
                           "'apt-get install -y libllvm19' (make setup does) or set DRJIT_LIBLLVM_PATH")
    os.environ["DRJIT_LIBLLVM_PATH"] = found[0]
    return found[0]


def _major(path: str) -> int:
    try:
        return int(path.rsplit(".so.", 1)[1].split(".")[0])
    except (IndexError, ValueError):
        return 0


def import_sionna():
    """Import Mitsuba and Sionna RT with a working LLVM; returns ``(mitsuba, sionna.rt)``."""
    ensure_drjit_llvm()
    import mitsuba as mi
    import sionna.rt as rt

    return mi, rt
