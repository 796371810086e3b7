"""Build the component FMUs from their sources (``fmus/``, :mod:`master.library.shipped`),
rebuilding only those whose sources changed.

Each FMU embeds its slave script, the whole model package ``fmus/orthoglide`` (under
``resources/orthoglide``) and the loader of its machine code ``fmus/native_code``. Its
cache key is the SHA-256 of those sources and of the pythonfmu version;
``<out>/<kind>.fmu.sha256`` records the key it was built from, so a fresh clone builds
once and later runs reuse the files.
"""
from __future__ import annotations

import hashlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import native_code

from master.cosim.errors import MasterError
from master.library.shipped import CHECKOUT, FMUS_DIR, MODEL_DIR

NATIVE_DIR = Path(native_code.__file__).resolve().parent
#: the packages every FMU embeds beside its slave script
PACKAGES = (MODEL_DIR, NATIVE_DIR)
#: where our FMUs are built and cached unless a command is told otherwise: the checkout's
#: build/fmus, or, for an installed copy (whose folder need not be the user's to write),
#: the user's cache (~/.cache/orthoglide-cosim/fmus, $ORTHOGLIDE_CACHE_DIR/fmus), a folder
#: kept private to the user as the model's machine code is (FMUs are code that runs)
DEFAULT_OUT = (CHECKOUT / "build" / "fmus" if CHECKOUT
               else native_code.cache_root() / "fmus")


def prepare(out: Path) -> Path:
    """The folder ``out`` made for FMUs to be written in; the default folder in the user's
    cache is made and checked private (:func:`native_code.make_private`), as any folder
    of the cache is."""
    out = Path(out)
    if CHECKOUT is None and os.path.abspath(out).startswith(
            os.path.abspath(native_code.cache_root()) + os.sep):
        try:
            return native_code.make_private(out)
        except native_code.NativeError as exc:
            raise FmuBuildError(f"{out}: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    return out


@dataclass(frozen=True)
class FmuSource:
    kind: str
    script: Path
    fmi: str = "2.0"            # "3.0": built with pythonfmu3


#: our component FMUs: kind -> slave script
SOURCES: dict[str, FmuSource] = {
    s.kind: s for s in (
        FmuSource("trajectory", FMUS_DIR / "trajectory" / "orthoglide_trajectory.py"),
        FmuSource("plant", FMUS_DIR / "plant" / "orthoglide_plant.py"),
        FmuSource("encoders", FMUS_DIR / "encoders" / "orthoglide_encoders.py"),
        FmuSource("encoders_fmi3", FMUS_DIR / "encoders" / "orthoglide_encoders_fmi3.py",
                  "3.0"),
        FmuSource("camera", FMUS_DIR / "camera" / "orthoglide_camera.py"),
        FmuSource("camera_image", FMUS_DIR / "camera" / "orthoglide_camera_image.py"),
        FmuSource("single_axis", FMUS_DIR / "controller" / "orthoglide_single_axis.py"),
        FmuSource("joint_ctc", FMUS_DIR / "controller" / "orthoglide_joint_ctc.py"),
        FmuSource("cartesian_ctc", FMUS_DIR / "controller" / "orthoglide_cartesian_ctc.py"),
        FmuSource("vision_ctc", FMUS_DIR / "controller" / "orthoglide_vision_ctc.py"),
    )
}


def source_hash(src: FmuSource) -> str:
    if src.fmi == "3.0":
        import pythonfmu3 as tool
    else:
        import pythonfmu as tool

    h = hashlib.sha256()
    h.update(f"{tool.__name__} {tool.__version__}\n".encode())
    for f in [src.script, *[p for d in PACKAGES for p in sorted(d.glob("*.py"))]]:
        h.update(f"{f.parent.name}/{f.name}".encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def fmu_path(kind: str, out: Path = DEFAULT_OUT) -> Path:
    return Path(out) / f"{kind}.fmu"


def is_fresh(kind: str, out: Path = DEFAULT_OUT) -> bool:
    path = fmu_path(kind, out)
    stamp = path.with_name(path.name + ".sha256")
    return path.is_file() and stamp.is_file() and stamp.read_text().strip() == \
        source_hash(SOURCES[kind])


def build(kind: str, out: Path = DEFAULT_OUT, force: bool = False) -> tuple[Path, bool]:
    """Build one FMU if its sources changed; returns (path, whether it was built)."""
    src = SOURCES[kind]
    if src.fmi == "3.0":
        from pythonfmu3.builder import FmuBuilder
    else:
        from pythonfmu.builder import FmuBuilder

    out = Path(out)
    path = fmu_path(kind, out)
    prepare(out)
    if not force and is_fresh(kind, out):
        return path, False
    tmp = path.with_name(path.name + f".tmp{os.getpid()}.fmu")
    added = str(src.script.parent)
    try:
        if src.fmi == "3.0":
            # pythonfmu3's builder takes a folder and names the file after the model
            import tempfile

            with tempfile.TemporaryDirectory(dir=out) as d:
                made = FmuBuilder.build_FMU(src.script, dest=d, project_files=list(PACKAGES))
                os.replace(made, tmp)
        else:
            FmuBuilder.build_FMU(src.script, dest=tmp, project_files=list(PACKAGES))
    finally:
        # the builder leaves the script's folder on sys.path; take it back off
        while added in sys.path:
            sys.path.remove(added)
    missing = _without_binary(tmp)
    if missing:
        tmp.unlink(missing_ok=True)
        raise FmuBuildError(f"the {kind} FMU: {FmuBuilder.__module__.split('.')[0]}'s builder "
                            f"made it without {missing} (its package is incomplete: "
                            "reinstall it); nothing was kept")
    os.replace(tmp, path)
    path.with_name(path.name + ".sha256").write_text(source_hash(src) + "\n")
    return path, True


class FmuBuildError(MasterError):
    """An FMU could not be built whole; nothing was kept."""

    exit_code = 1


def _without_binary(fmu: Path) -> str | None:
    """What a built FMU lacks to run on this machine (its shared library for this
    platform, named after its model identifier), or None if it has it."""
    import zipfile

    from defusedxml import ElementTree

    platform = {"linux": "linux64", "darwin": "darwin64"}.get(sys.platform, "win64")
    ext = {"linux64": ".so", "darwin64": ".dylib"}.get(platform, ".dll")
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    ident = next((e.get("modelIdentifier") for e in root.iter()
                  if e.tag in ("CoSimulation", "ModelExchange")), None)
    fmi3 = {"linux64": "x86_64-linux", "darwin64": "x86_64-darwin"}.get(platform,
                                                                       "x86_64-windows")
    wanted = [f"binaries/{platform}/{ident}{ext}", f"binaries/{fmi3}/{ident}{ext}"]
    return None if ident and any(w in names for w in wanted) else wanted[0]


def build_all(out: Path = DEFAULT_OUT, kinds=None, force: bool = False) -> list[tuple[str, Path, bool]]:
    """Build every FMU (or those of ``kinds``); returns (kind, path, built) rows."""
    return [(k, *build(k, out, force)) for k in (kinds or SOURCES)]
