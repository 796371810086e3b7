"""This project's component library: the Orthoglide's plant, sensors, trajectory source and
controllers (:mod:`orthoglide.components`) as component kinds of the co-simulation core
(:mod:`master.cosim.kinds`), each built into its FMU in one of three flavours:

- ``native`` (the default): a standalone FMI 2.0 FMU, the kind's compiled step with a C
  FMI layer, no Python inside (:mod:`master.library.native`);
- ``native-fmi3``: the same as an FMI 3.0 FMU;
- ``pythonfmu``: the pythonfmu FMU, which embeds the model package and runs it in the
  host's Python (:mod:`master.library.build`).

A kind without a compiled step (the image camera; ``encoders_fmi3``, a pythonfmu3 FMU by
definition) has its pythonfmu FMU only, and where standalone FMUs cannot be built (no C
compiler, another platform) the pythonfmu ones run: the run says so, once per process.

Registered with the core by the entry point ``orthoglide`` of the group
``master.cosim.libraries`` (``pyproject.toml``); the core never imports this package.
"""
from __future__ import annotations

from pathlib import Path

from master.cosim.errors import InputError
from master.cosim.kinds import Kind
from master.cosim.variables import Variable

from . import build

#: the flavours of our FMUs (the first is the default); see the module docstring
FLAVOURS = ("native", "native-fmi3", "pythonfmu")


def _variables(cls) -> dict[str, Variable]:
    from orthoglide.fmi_common import variability_name   # the FMUs' own rule

    return {v.name: Variable(v.name, v.causality, v.type, v.unit, variability_name(v),
                             v.start, v.min, v.max) for v in cls.VARIABLES}


class Orthoglide:
    """The library object the core reads (:class:`master.cosim.kinds.Library`)."""

    name = "orthoglide"
    default_fmu_dir: Path = build.DEFAULT_OUT
    flavours = FLAVOURS

    def __init__(self) -> None:
        self._kinds: dict[str, Kind] | None = None
        self._said: set[str] = set()        # what fell back to pythonfmu, told once
        self._given: set[Path] = set()      # folders whose FMUs run as they are

    def kinds(self) -> dict[str, Kind]:
        if self._kinds is None:
            from orthoglide.components import KINDS, ComponentError

            self._kinds = {
                name: Kind(name, _variables(cls), cls.problems, cls, (ComponentError,),
                           cls.ROLE, cls.ACCURACY, self.name)
                for name, cls in KINDS.items()}
        return self._kinds

    def _native(self, kind: str, flavour: str | None, report) -> str | None:
        """Why ``kind`` runs its pythonfmu FMU in this flavour (None: it does not), said
        once per process."""
        from . import native

        if flavour not in native.FLAVOURS:
            return None
        if kind not in native.KINDS:
            why = (f"{kind} has no standalone FMU (it is the pythonfmu3 FMU of the "
                   "encoders; the encoders' FMI 3.0 standalone FMU is native-fmi3): its "
                   "pythonfmu FMU runs")
            key = kind
        else:
            try:
                native.target()
                native.compiler()
                return None
            except native.NativeBuildError as exc:
                why = f"standalone FMUs cannot be built here ({exc}): the pythonfmu FMUs run"
                key = "build"
        if report is not None and key not in self._said:
            self._said.add(key)
            report(why)
        return why

    def fmu(self, kind: str, fmu_dir: Path, flavour: str | None = None,
            report=None) -> Path:
        from . import native

        given = self._as_given(kind, fmu_dir, flavour)
        if given is not None:
            return given
        if self._native(kind, flavour, report) is None and flavour in native.FLAVOURS:
            try:
                return native.build(kind, fmu_dir, flavour)[0]
            except native.NativeBuildError as exc:
                if report is not None and "build" not in self._said:
                    self._said.add("build")
                    report(f"the standalone FMU of {kind} cannot be built ({exc}): the "
                           "pythonfmu FMUs run")
        return build.build(kind, fmu_dir)[0]

    def build_of(self, kind: str, flavour: str | None) -> str | None:
        """The build ``kind`` runs in when asked for ``flavour`` (its fallback included)."""
        return "pythonfmu" if self._native(kind, flavour, None) is not None else flavour

    def built(self, kinds, fmu_dir: Path) -> list[Path]:
        """The files these (kind, flavour) pairs run from in ``fmu_dir`` once
        :meth:`fmu` has made them: each FMU and its stamp (the standalone build where it
        was made, else the pythonfmu one). What a study sends to workers that are to run
        this process's builds (:mod:`master.study.carry`); InputError naming the first
        that is missing."""
        from . import native

        out: list[Path] = []
        for kind, flavour in sorted(kinds, key=lambda kf: (kf[0], kf[1] or "")):
            if kind not in build.SOURCES and kind not in native.KINDS:
                continue                                    # no FMU of its own
            path = self._made(kind, Path(fmu_dir), flavour)
            if path is None:
                raise InputError(f"{kind}: no FMU built in {fmu_dir} to send to the workers "
                                 "(build it first: python -m master build)")
            out += [p for p in (path, path.with_name(path.name + ".sha256")) if p not in out]
        return out

    def _made(self, kind: str, fmu_dir: Path, flavour: str | None) -> Path | None:
        """The FMU of ``kind`` that a run in ``flavour`` finds in ``fmu_dir`` (None if
        there is none): the standalone build, if the flavour asks for one and it is
        there, else the pythonfmu build."""
        from . import native

        found = []
        if flavour in native.FLAVOURS and kind in native.KINDS:
            found.append(native.fmu_path(kind, fmu_dir, flavour))
        if kind in build.SOURCES:
            found.append(build.fmu_path(kind, fmu_dir))
        return next((p for p in found if p.is_file()), None)

    def run_as_given(self, fmu_dir: Path) -> None:
        """Run the FMUs in ``fmu_dir`` as they are, whatever this process would build: a
        study's worker given the client's builds (:mod:`master.study.carry`), whose own
        compiler or fallback could make other files. A kind missing from it is built
        there as usual."""
        self._given.add(Path(fmu_dir).resolve())

    def _as_given(self, kind: str, fmu_dir: Path, flavour: str | None) -> Path | None:
        if Path(fmu_dir).resolve() not in self._given:
            return None
        return self._made(kind, Path(fmu_dir), flavour)

    def stale(self, kinds, fmu_dir: Path) -> list[str]:
        from . import native

        out = []
        for kind, flavour in kinds:
            if self._as_given(kind, fmu_dir, flavour) is not None:
                continue
            if flavour in native.FLAVOURS and kind in native.KINDS and \
                    self._native(kind, flavour, None) is None:
                fresh = native.is_fresh(kind, fmu_dir, flavour)
            else:
                fresh = kind not in build.SOURCES or build.is_fresh(kind, fmu_dir)
            if not fresh and kind not in out:
                out.append(kind)
        return out

    @staticmethod
    def measure(res) -> dict:
        """A run's accuracy, the study's figures (:func:`master.study.metrics.accuracy`),
        which every summary of a run gives after its status."""
        from master.study.metrics import accuracy

        return accuracy(res)

    @staticmethod
    def check_environment() -> None:
        """``ORTHOGLIDE_KERNELS``, if set, names a way to run the model's kernels (auto,
        native, numba): InputError naming the variable otherwise."""
        from orthoglide import kernel_api

        try:
            kernel_api.choice()
        except kernel_api.ChoiceError as exc:
            raise InputError(str(exc)) from None

    def prepare(self, many: bool = False, report=None, scenario=None, mode: str = "fmu") -> str:
        """Load the model's compiled code where this process will run it: in-process, or
        in a pythonfmu FMU of ours (a kind in that flavour or without a standalone FMU, or
        an FMU file made by PythonFMU, whose Python must find the code loaded by the main
        thread: first loaded inside an FMU call, numba's state can corrupt the heap at
        exit). A run of standalone FMUs alone needs none of it."""
        from orthoglide import kernel_api

        from . import native

        self.check_environment()
        if scenario is not None and mode == "fmu" and not any(
                self._runs_python(c, native) for c in scenario.components):
            return "none (standalone FMUs)"
        # the machine code (no numba to load), which the compiled tick loop calls too
        return kernel_api.load("native", None if many else report)

    @staticmethod
    def _runs_python(c, native) -> bool:
        if c.kind is not None:
            return c.flavour not in native.FLAVOURS or c.kind not in native.KINDS
        from master.cosim.fmu_info import model_description

        try:
            return (model_description(c.fmu_path).generationTool or "").startswith("PythonFMU")
        except Exception:  # noqa: BLE001 - an unreadable file fails where it is loaded
            return False


LIBRARY = Orthoglide()


def default_metrics(raw: dict, path: Path) -> tuple[dict, list[str]]:
    """A scenario transform: a system with components named ``trajectory`` and ``plant``
    and no ``metrics`` key measures the plant's pose against the trajectory's, over the
    whole run (``metrics: null`` turns it off)."""
    comps = raw.get("components")
    if "metrics" not in raw and isinstance(comps, dict) and {"trajectory", "plant"} <= set(comps):
        raw = {**raw, "metrics": {"reference": "trajectory.{x,y,z}",
                                  "actual": "plant.{x,y,z}"}}
    return raw, []
