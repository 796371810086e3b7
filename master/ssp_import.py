"""Read an SSP package made elsewhere into a scenario our master runs (``import``).

Components come from the ``ssd:Component`` elements whose source is an FMU (in the package
or a path relative to it), in document order (the stepping order); parameter values from
their parameter bindings (inline ``ssv:ParameterSet`` or an ``.ssv`` file); connections from
``ssd:Connection``; the stop time from ``ssd:DefaultExperiment`` and the step from its Open
Simulation Platform ``FixedStepAlgorithm`` annotation unless given. The system runs in
Jacobi stepping, the semantics of the tools that write SSP, unless told otherwise.
"""
from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .errors import ScenarioError

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
      "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations"}


def _parameters(binding, base: Path, where: str) -> dict:
    src = binding.get("source")
    if src:
        path = base / src
        if not path.is_file():
            raise ScenarioError(f"{where}: parameter binding source {src!r}: no such file")
        root = ET.parse(path).getroot()
    else:
        root = binding.find("ssd:ParameterValues", NS)
        if root is None:
            return {}
    out = {}
    for p in root.iterfind(".//ssv:Parameter", NS):
        child = next(iter(p), None)
        if child is None:
            continue
        kind, value = child.tag.split("}")[1], child.get("value")
        if kind == "Real":
            out[p.get("name")] = float(value)
        elif kind in ("Integer", "Enumeration"):
            out[p.get("name")] = int(value)
        elif kind == "Boolean":
            out[p.get("name")] = value.lower() in ("true", "1")
        else:
            out[p.get("name")] = value
    return out


def read(ssp: Path, workdir: Path | None = None, step: float | None = None,
         stop_time: float | None = None, algorithm: str = "jacobi") -> tuple[dict, Path]:
    """The scenario dict of an SSP package (unpacked into ``workdir``) and its location."""
    ssp = Path(ssp)
    where = str(ssp)
    if ssp.is_dir():
        base = ssp
    else:
        try:
            z = zipfile.ZipFile(ssp)
        except (zipfile.BadZipFile, OSError) as exc:
            raise ScenarioError(f"{where}: not an SSP package ({exc})") from None
        base = Path(workdir or tempfile.mkdtemp(prefix="ssp-"))
        z.extractall(base)
    ssd = base / "SystemStructure.ssd"
    if not ssd.is_file():
        raise ScenarioError(f"{where}: no SystemStructure.ssd in the package")
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(f"{where}: SystemStructure.ssd: malformed XML ({exc})") from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError(f"{where}: SystemStructure.ssd has no ssd:System")
    comps = {}
    for c in system.iterfind("ssd:Elements/ssd:Component", NS):
        name, src = c.get("name"), c.get("source", "")
        if not src.endswith(".fmu"):
            raise ScenarioError(f"{where}: component {name!r}: source {src!r} is not an FMU")
        entry = {"fmu": str((base / src).resolve())}
        params = {}
        for b in c.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            params.update(_parameters(b, base, f"{where}: component {name!r}"))
        if params:
            entry["parameters"] = params
        comps[name] = entry
    if not comps:
        raise ScenarioError(f"{where}: the system has no FMU component")
    conns = [f"{e.get('startElement')}.{e.get('startConnector')} -> "
             f"{e.get('endElement')}.{e.get('endConnector')}"
             for e in system.iterfind("ssd:Connections/ssd:Connection", NS)]
    exp = root.find("ssd:DefaultExperiment", NS)
    if stop_time is None:
        stop = exp.get("stopTime") if exp is not None else None
        if stop is None:
            raise ScenarioError(f"{where}: no DefaultExperiment stopTime; give --stop-time")
        stop_time = float(stop)
    if step is None:
        fixed = root.find(".//osp:FixedStepAlgorithm", NS)
        if fixed is None or fixed.get("baseStepSize") is None:
            raise ScenarioError(f"{where}: no fixed step in the package; give --step")
        step = float(fixed.get("baseStepSize"))
    names = set(comps)
    metrics = ({} if {"trajectory", "plant"} <= names else None)
    raw = {"name": root.get("name") or ssp.stem, "stop_time": stop_time,
           "rate_hz": 1.0 / step, "algorithm": algorithm, "components": comps,
           "connections": conns, "metrics": metrics}
    if "controller" not in names:
        raw["controller"] = next(iter(comps))
    return raw, base / "imported.yaml"
