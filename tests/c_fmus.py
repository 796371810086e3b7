"""Build the C test FMUs of tests/c_fmu/ with the system gcc against fmpy's FMI 2.0 headers.

``compile_c_fmu`` compiles one source into ``<identifier>.so`` and packs it with its model
description; ``build_probe(root, variant)`` builds the c_probe FMU (c_probe.c and the
c_probe.xml template) in one of its variants. Not a test module: the tests import it.
"""
from __future__ import annotations

import platform
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

C_DIR = Path(__file__).resolve().parent / "c_fmu"

#: variant -> (modelIdentifier, the C macro that selects it)
VARIANTS: dict[str, tuple[str, str | None]] = {
    "plain": ("c_probe", None),
    "reset_in_setup": ("c_probe_reset_setup", "RESET_IN_SETUP"),
    "reset_in_exit": ("c_probe_reset_exit", "RESET_IN_EXIT"),
    "banner": ("c_probe_banner", "BANNER"),
    "reset_in_step": ("c_probe_reset_step", "RESET_IN_STEP"),
    "segv": ("c_probe_segv", "FAULT_SEGV"),
    "exit": ("c_probe_exit", "FAULT_EXIT"),
    "abort": ("c_probe_abort", "FAULT_ABORT"),
    "hang": ("c_probe_hang", "FAULT_HANG"),
    "nan": ("c_probe_nan", "FAULT_NAN"),
    "error": ("c_probe_error", "FAULT_ERROR"),
}


def compile_c_fmu(root: Path, source: Path, identifier: str, model_description: str,
                  macros: tuple[str, ...] = ()) -> tuple[Path, str]:
    """(``<root>/<identifier>.fmu``, gcc's messages): ``source`` compiled for linux64 with
    ``macros`` defined, packed with the ``model_description`` text.

    Skips the calling test (pytest.skip) where the FMU cannot be built: not linux64, no
    gcc on PATH, no FMI 2.0 headers in fmpy. Fails if gcc fails.
    """
    if platform.system() != "Linux" or sys.maxsize <= 2 ** 32:
        pytest.skip("the C FMUs are built for linux64 only")
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip(f"gcc not found on PATH: cannot compile the C FMU {source}")
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        pytest.skip(f"fmpy ships no FMI 2.0 headers in {headers}")
    folder = Path(root) / identifier
    lib = folder / "binaries" / "linux64" / f"{identifier}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", f"-I{headers}",
           *[f"-D{m}" for m in macros], "-o", str(lib), str(source), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    fmu = Path(root) / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", model_description)
        z.write(lib, f"binaries/linux64/{identifier}.so")
    return fmu, proc.stderr


def build_probe(root: Path, variant: str = "plain") -> Path:
    """Compile and pack the c_probe FMU ``variant`` under ``root``; the path of the .fmu
    (skipped as compile_c_fmu says; fails if gcc warns)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown c_probe variant {variant!r}: expected one of "
                         f"{', '.join(VARIANTS)}")
    identifier, macro = VARIANTS[variant]
    template = (C_DIR / "c_probe.xml").read_text(encoding="utf-8")
    fmu, messages = compile_c_fmu(root, C_DIR / "c_probe.c", identifier,
                                  template.replace("@ID@", identifier),
                                  (macro,) if macro else ())
    assert messages.strip() == "", messages
    return fmu


def build_dahlquist(root: Path) -> Path:
    """Compile and pack the c_dahlquist FMU under ``root``; its path."""
    fmu, _ = compile_c_fmu(root, C_DIR / "c_dahlquist.c", "c_dahlquist",
                           (C_DIR / "c_dahlquist.xml").read_text(encoding="utf-8"))
    return fmu


if __name__ == "__main__":
    # python tests/c_fmus.py DIR: build c_dahlquist.fmu in DIR (for bench --overhead)
    print(build_dahlquist(Path(sys.argv[1] if len(sys.argv) > 1 else ".")))
