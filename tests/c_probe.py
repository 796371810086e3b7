"""Build the c_probe test FMU (tests/c_fmu/c_probe.c and c_probe.xml) in one of its variants.

``build_probe(root, variant)`` compiles the C source with the system gcc against fmpy's FMI
2.0 headers (the variant's macro defined), writes the model description with the variant's
identifier, and zips both into ``<root>/<identifier>.fmu``. Not a test module: the tests
that need the probe import it (``from c_probe import build_probe``).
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
}


def build_probe(root: Path, variant: str = "plain") -> Path:
    """Compile and pack the c_probe FMU ``variant`` under ``root``; the path of the .fmu.

    Skips the calling test (pytest.skip) where the FMU cannot be built: not linux64, no
    gcc on PATH, no FMI 2.0 headers in fmpy. Fails if gcc fails or warns.
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown c_probe variant {variant!r}: expected one of "
                         f"{', '.join(VARIANTS)}")
    identifier, macro = VARIANTS[variant]
    if platform.system() != "Linux" or sys.maxsize <= 2 ** 32:
        pytest.skip("the C FMU is built for linux64 only")
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found on PATH: cannot compile the C FMU tests/c_fmu/c_probe.c")
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        pytest.skip(f"fmpy ships no FMI 2.0 headers in {headers}")

    folder = Path(root) / identifier
    lib = folder / "binaries" / "linux64" / f"{identifier}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", f"-I{headers}",
           *([f"-D{macro}"] if macro else []), "-o", str(lib), str(C_DIR / "c_probe.c"), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr.strip() == "", \
        f"{' '.join(cmd)}\n{proc.stderr}"

    md = folder / "modelDescription.xml"
    template = (C_DIR / "c_probe.xml").read_text(encoding="utf-8")
    md.write_text(template.replace("@ID@", identifier), encoding="utf-8")
    fmu = Path(root) / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(md, "modelDescription.xml")
        z.write(lib, f"binaries/linux64/{identifier}.so")
    return fmu
