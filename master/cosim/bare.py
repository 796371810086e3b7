"""Run an FMU on its own, as ``fmpy simulate`` does: ``python -m master run MODEL.fmu``.

The FMU becomes a scenario of one component, named after the file, checked and run as any
scenario (so every refusal of a scenario applies), with:

- the start time, stop time and step from the options, else from the FMU's default
  experiment, else fmpy's defaults (start 0, stop start + 1 s, a step that divides the run
  into 500 to 1000 steps: :func:`fmpy.simulation.auto_interval`). The step is in seconds;
  fmpy's doubling of a default experiment's step until the run has at most 1000 steps is
  not done here: the step is the FMU's;
- ``set``: values of parameters and inputs by name (``--set NAME=VALUE``; text is read as
  the variable's type: ``1e-5`` for a Real, ``true`` for a Boolean);
- ``input``: a CSV file in FMPy's convention: its first column is the time, every other
  column names an input of the FMU (a column that names none is an error, not ignored);
  a continuous Real input is interpolated linearly, any other held (as fmpy applies them);
- ``output``: the outputs to record (default: every output the results can hold).

A problem is said naming the option it came from (``--set k``, ``--stop-time``), or the
default experiment where the value was the FMU's.
"""
from __future__ import annotations

import csv
import re
from pathlib import Path

from .errors import ScenarioError
from .messages import close, shown

#: where a run's start, stop and step come from when the options do not give them
_DEFAULTS = ("start_time", "stop_time", "step")


def _component_name(path: Path) -> str:
    """The component's name: the file's stem, as a name a scenario may give (letters,
    digits and underscores, not starting with a digit)."""
    name = re.sub(r"\W", "_", path.stem)
    return name if name and not name[0].isdigit() else f"fmu_{name}"


def _auto_step(duration: float) -> float:
    """fmpy's step for a run of ``duration`` s without one (500 to 1000 steps)."""
    from fmpy.simulation import auto_interval

    return float(auto_interval(duration))


def _typed(var, text, option: str, where: str):
    """A value given as text (``--set``) read as the variable's type; a value that is not
    text (the API's) passes as it is, for the scenario's checks."""
    if not isinstance(text, str):
        return text
    if getattr(var, "shape", ()):          # an FMI 3.0 array: a list, nested as its shape
        import yaml

        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = None
        if not isinstance(value, list):
            dims = ",".join(str(d) for d in var.shape)
            raise ScenarioError(f"{where}: {option}: {var.name} is an array [{dims}]: "
                                f"expected a list such as [1, 2] instead of {shown(text)}")
        return _elements(var, value, option, where)
    if var.type == "String":
        return text
    t = text.strip()
    try:
        if var.type == "Real":
            return float(t)
        if var.type in ("Integer", "Enumeration"):
            return int(t)
        if var.type == "Boolean":
            low = t.lower()
            if low in ("true", "1"):
                return True
            if low in ("false", "0"):
                return False
            raise ValueError(t)
    except ValueError:
        pass
    want = {"Real": "a number", "Integer": "an integer", "Enumeration": "an integer",
            "Boolean": "true or false"}.get(var.type, f"a {var.type} value")
    raise ScenarioError(f"{where}: {option}: {var.name} is a {var.type}: expected {want} "
                        f"instead of {shown(text)}")


def _elements(var, value, option: str, where: str):
    """A list's items read as the array's type (YAML reads 1e-5 as text); lists kept."""
    from .scenario import replace_shape

    scalar = replace_shape(var)
    return [_elements(var, v, option, where) if isinstance(v, list) else
            _typed(scalar, v, option, where) for v in value]


def _csv_columns(path: Path, option: str) -> list[str]:
    try:
        with open(path, newline="") as f:
            header = next(csv.reader(f), [])
    except OSError as exc:
        raise ScenarioError(f"{option}: {path}: cannot read it ({exc.strerror or exc})") \
            from None
    header = [h.strip() for h in header]
    if len(header) < 2:
        raise ScenarioError(f"{option}: {path}: expected a header row with the time first, "
                            "then one column per input (FMPy's convention)")
    return header


def scenario_dict(fmu: str | Path, *, start_time: float | None = None,
                  stop_time: float | None = None, step: float | None = None,
                  values: dict | None = None, input: str | Path | None = None,
                  output: list[str] | tuple[str, ...] | None = None) -> tuple[dict, dict]:
    """The scenario (a dict) that runs ``fmu`` alone, and where each of its keys came from
    (key -> the option, or the default experiment), for :func:`load`'s messages. Raises
    ScenarioError, naming the option, for a name the FMU does not have."""
    from .fmu_info import model_description, problem
    from .scenario import fmu_variables

    path = Path(fmu).resolve()
    where = str(path)
    if not path.is_file():
        raise ScenarioError(f"{fmu}: no such FMU file")
    trouble = problem(path)
    if trouble:
        raise ScenarioError(f"{where}: {trouble}")
    name = _component_name(path)
    variables = fmu_variables(path)
    de = model_description(path).defaultExperiment
    origin: dict[str, str] = {}
    times = {}
    for key, given, attr in (("start_time", start_time, "startTime"),
                             ("stop_time", stop_time, "stopTime"),
                             ("step", step, "stepSize")):
        option = "--" + key.replace("_", "-")
        if given is not None:
            times[key], origin[key] = float(given), option
        elif de is not None and getattr(de, attr, None) is not None:
            times[key] = float(getattr(de, attr))
            origin[key] = f"{option} (the FMU's default experiment {attr}=" \
                          f"{getattr(de, attr)})"
    times.setdefault("start_time", 0.0)
    origin.setdefault("start_time", "--start-time (default 0)")
    if "stop_time" not in times:
        times["stop_time"] = times["start_time"] + 1.0
        origin["stop_time"] = "--stop-time (default: start + 1 s, as fmpy)"
    if "step" not in times:
        duration = times["stop_time"] - times["start_time"]
        if duration > 0:
            times["step"] = _auto_step(duration)
            origin["step"] = f"--step (default {times['step']:g} s, fmpy's for the run)"
    comp: dict = {"fmu": str(path)}
    for text, value in (values or {}).items():
        var = variables.get(text)
        option = f"--set {text}"
        if var is None:
            raise ScenarioError(f"{where}: {option}: the FMU has no variable {text!r}"
                                f"{close(text, variables)}")
        if var.causality == "input":
            comp.setdefault("inputs", {})[text] = _typed(var, value, option, where)
            origin[f"components.{name}.inputs.{text}"] = option
        elif var.causality == "parameter" and var.variability != "constant":
            comp.setdefault("parameters", {})[text] = _typed(var, value, option, where)
            origin[f"components.{name}.parameters.{text}"] = option
        else:
            what = "a constant" if var.variability == "constant" else f"an {var.causality}"
            raise ScenarioError(f"{where}: {option}: {text} is {what}, not a parameter or an "
                                "input that a run may set")
    if input is not None:
        csv_path = Path(input).resolve()
        option = f"--input {input}"
        header = _csv_columns(csv_path, option)
        for col in header[1:]:
            var = variables.get(col)
            if var is None or var.causality != "input":
                inputs = [n for n, v in variables.items() if v.causality == "input"]
                raise ScenarioError(
                    f"{option}: column {col!r} is not an input of {path.name}"
                    + (close(col, inputs) or f" (its inputs: {', '.join(inputs)})"
                       if inputs else " (it has none)")
                    + "; FMPy's convention: the time first, then one column per input")
            if col in comp.get("inputs", {}):
                raise ScenarioError(f"{option}: column {col!r}: the input is also given "
                                    f"by --set {col}; give it one value")
            linear = var.type == "Real" and var.variability == "continuous"
            comp.setdefault("inputs", {})[col] = {
                "file": str(csv_path), "column": col, "time": header[0],
                "interpolation": "linear" if linear else "hold"}
            origin[f"components.{name}.inputs.{col}"] = f"{option}: column {col!r}"
    raw = {"name": name, **times, "components": {name: comp}}
    if output:
        raw["record"] = [f"{name}.{o}" for o in output]
        origin["record"] = "--output"
    return raw, origin


def load(fmu: str | Path, **options):
    """The checked scenario that runs ``fmu`` alone (:func:`scenario_dict`'s options), its
    problems named by the options they came from."""
    from .scenario import from_dict

    raw, origin = scenario_dict(fmu, **options)
    path = Path(fmu).resolve()
    try:
        return from_dict(raw, path)
    except ScenarioError as exc:
        raise ScenarioError([_renamed(p, str(path), origin) for p in exc.problems]) from None


def _renamed(problem: str, where: str, origin: dict) -> str:
    """A scenario check's sentence with the scenario's key replaced by the option it came
    from (``components.m.parameters.k`` -> ``--set k``)."""
    prefix = f"{where}: "
    if not problem.startswith(prefix):
        return problem
    rest = problem[len(prefix):]
    for key in sorted(origin, key=len, reverse=True):
        if rest.startswith(key) and rest[len(key):len(key) + 1] in (":", ".", "["):
            return prefix + origin[key] + rest[len(key):]
    return problem


def with_times(raw: dict, start_time: float | None = None, stop_time: float | None = None,
               step: float | None = None) -> dict:
    """A scenario's content with the run's times replaced (``run SCENARIO --stop-time``):
    a step given replaces the scenario's base tick, its rate_hz or its step."""
    raw = dict(raw)
    for key, value in (("start_time", start_time), ("stop_time", stop_time)):
        if value is not None:
            raw[key] = float(value)
    if step is not None:
        raw.pop("rate_hz", None)
        raw["step"] = float(step)
    return raw
