"""Compile generated C with the system compiler and call it through ctypes (tests only)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np

CC = shutil.which("cc") or shutil.which("gcc")
FLAGS = ["-std=c99", "-O2", "-Wall", "-Werror", "-Wno-unused-function",
         "-Wno-unused-const-variable", "-fPIC", "-shared"]

_VEC = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
FUNCTIONS = ("lgm_rhs", "lgm_jac", "lgm_outputs", "lgm_algebraic")


def build(text: str, folder: Path, name: str = "model") -> ctypes.CDLL:
    """``text`` compiled into ``folder/name.so`` (warnings are errors) and loaded."""
    src = folder / f"{name}.c"
    src.write_text(text, encoding="ascii")
    out = folder / f"{name}.so"
    r = subprocess.run([CC, *FLAGS, "-o", str(out), str(src), "-lm"], capture_output=True,
                       text=True, check=False)
    assert r.returncode == 0, r.stderr[:4000]
    lib = ctypes.CDLL(str(out))
    for f in FUNCTIONS:
        fn = getattr(lib, f)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_double, _VEC, _VEC, _VEC, _VEC, _VEC, _VEC]
    lib.lgm_prepare.restype = ctypes.c_int
    lib.lgm_prepare.argtypes = [_VEC, _VEC]
    return lib
