"""Where the files this package ships are, in a source checkout and in an installed copy.

The FMUs' slave scripts (``fmus/<component>/*.py``), the C FMI layer of the standalone
FMUs (``fmus/native``) and the scenarios (``scenarios/*.yaml``) are data, not modules. In a
checkout of the repository (and an editable install of it, ``pip install -e .``) they are
read where they are, beside the model package ``fmus/orthoglide`` that is imported; in a
plain install (``pip install .``, a wheel) they are the package data of the distribution,
installed as the packages ``orthoglide_fmus`` and ``orthoglide_scenarios``. The rule is one:
the copy that sits with the imported model package wins, so that a checkout's edits are
what a run builds.

Where the FMUs are built from them is :data:`master.library.build.DEFAULT_OUT`.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import orthoglide

MODEL_DIR = Path(orthoglide.__file__).resolve().parent


def _checkout() -> Path | None:
    """The repository's folder the model package was imported from, or None (an install)."""
    root = MODEL_DIR.parent.parent
    if (root / "pyproject.toml").is_file() and (root / "fmus" / "trajectory").is_dir():
        return root
    return None


def _installed(package: str) -> Path:
    """The folder of the installed data package ``package`` (a namespace package: a
    folder without ``__init__.py``)."""
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.submodule_search_locations:
        return Path(list(spec.submodule_search_locations)[0])
    # neither a checkout nor a whole install: where the data would be, so that a missing
    # file is named by the first read of it
    return MODEL_DIR.parent / package


#: the repository's folder, or None when the package runs from an install
CHECKOUT = _checkout()
#: the FMUs' sources: one folder per component with its slave scripts, and native/
FMUS_DIR = CHECKOUT / "fmus" if CHECKOUT else _installed("orthoglide_fmus")
#: the C FMI layer of the standalone FMUs (src/, include/)
C_DIR = FMUS_DIR / "native"
#: the shipped scenarios, which commands also find by name (``run square``)
SCENARIOS = CHECKOUT / "scenarios" if CHECKOUT else _installed("orthoglide_scenarios")


def scenario_names() -> list[str]:
    """The shipped scenarios' names (their files' stems), sorted."""
    return sorted(p.stem for p in SCENARIOS.glob("*.yaml"))


def bare_name(path: Path) -> bool:
    """Whether ``path`` could name a shipped scenario: no folder, and no suffix or a YAML
    one."""
    return path.parent == Path(".") and path.suffix in ("", ".yaml", ".yml")


def find_scenario(given: str | Path) -> Path:
    """A scenario file as given, or, if no such file exists and ``given`` is a
    :func:`bare_name`, the shipped scenario of that name; else ``given`` unchanged, so
    that the reader names the missing file."""
    path = Path(given)
    if path.exists() or not bare_name(path):
        return path
    return _shipped(path) or path


def _shipped(name: Path) -> Path | None:
    """The shipped scenario a bare name names (``square``, ``square.yaml``), if any."""
    stem = name.stem if name.suffix else name.name
    shipped = SCENARIOS / f"{stem}.yaml"
    return shipped if shipped.is_file() else None


def beside(folder: Path, given: str) -> Path:
    """A file that a sweep or study file names (its scenario, its sweep, a figure's
    scenarios), relative to the naming file's ``folder``; where no such file exists and
    ``given`` is a :func:`bare_name`, the shipped scenario of that name, as on the command
    line (a file beside wins)."""
    path = (Path(folder) / given).resolve()
    if path.exists() or not bare_name(Path(given)):
        return path
    return _shipped(Path(given)) or path


__all__ = ["CHECKOUT", "FMUS_DIR", "C_DIR", "SCENARIOS", "MODEL_DIR", "scenario_names",
           "bare_name", "find_scenario", "beside"]
