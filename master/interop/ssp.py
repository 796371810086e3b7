"""Export a scenario's system as an SSP 1.0 package for other co-simulation tools.

The package is a zip: ``SystemStructure.ssd`` and ``resources/<component>.fmu``. Component
names are the scenario's, so ``component.variable`` means the same in every tool. Every
parameter value the scenario resolves (its own values, the controller's identification-
perturbed model, each component's derived seed) is an inline ``ssv:ParameterSet`` named
``initialValues`` in the component's parameter bindings (or, with ``ssv_files``,
``resources/<component>.ssv``), and so is the constant value of an unconnected input (a
time-series input has no SSP form: refused). A connection's transformation is written as
``ssc:LinearTransformation`` or an Integer/Boolean mapping transformation. The default
experiment carries the stop time and, as an Open Simulation Platform annotation, the fixed
base step; a component with its own rate a step-size hint. Beside it, our own annotation
(type ``org.orthoglide-cosim.study``, :func:`study`) carries what ``run`` reports with: the
scenario's name, base rate, controller and stepping algorithm, and its accuracy metrics
(the reference and actual signals and the window, in s). :mod:`master.interop.ssp_import`
reads all of this back.

Measured here (see tests/test_cross_master.py): libcosim (libcosimpy) reads the package
with ``CosimExecution.from_ssp_file`` and applies each component's first parameter set;
ecos (ecospy) needs the set's name at ``init(0.0, "initialValues")``, matches the XML
prefixes ``ssd:``/``ssc:``/``ssv:`` literally and ignores the annotations (its step is
given to its API). Both exchange values in initialisation mode, which our FMUs support.
Both run a package with our study annotation as one without (the standard lets a tool
ignore an annotation whose type it does not know). Neither runs a system that uses an FMU's
Enumeration variable, which is written as SSP 1.0 has it (:class:`_Enumerations`).
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from master.library import build
from master.cosim import scenario
from master.cosim.errors import ScenarioError
from master.interop.ssp_import import STUDY, STUDY_NS, STUDY_VERSION, enumerations

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: one name for every component's parameter set: ecos applies a set only when its name is
#: passed to init(); libcosim takes each component's first set
PARAMETER_SET = "initialValues"
_TYPES = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String",
          "Enumeration": "Integer"}


def _value(vtype: str, value) -> str:
    if vtype == "Real":
        return repr(float(value))          # repr: shortest round-trip form, no digits lost
    if vtype in ("Integer", "Enumeration"):
        return str(int(value))
    if vtype == "Boolean":
        return "true" if value else "false"
    return str(value)


def _values(sc: scenario.Scenario, comp: scenario.Component) -> dict:
    """What the component's parameter set holds: its parameters, then the constant values
    of its unconnected inputs (SSP sets any connector's value this way; our import reads
    an input's entry back as an input value)."""
    out = dict(comp.parameters)
    for given in sc.inputs:
        if given.component == comp.name:
            if given.values is not None:
                raise ScenarioError(
                    f"{sc.path}: components.{comp.name}.inputs.{given.variable}: a time "
                    f"series ({given.source}) has no SSP form; export refuses it rather "
                    "than write a system that would run without it")
            out[given.variable] = given.constant
    return out


class _Enumerations:
    """The SSD's ``ssd:Enumerations``: one ``ssc:Enumeration`` (its items, from the FMU's
    TypeDefinitions) per distinct declared type of the components' Enumeration variables.
    SSP 1.0 types an Enumeration connector as ``ssc:Enumeration name=...`` referring to it,
    and gives an Enumeration value as ``ssv:Enumeration`` with the item's name: an
    Enumeration written as an Integer is a variable of another type to a tool that reads
    the FMU (ecos then finds no Integer of that name and stops). Two FMUs whose types share
    a name but not their items get two names (the second prefixed with its component).

    An Enumeration variable gets a connector only where the system uses it (a connection
    or a value): the standard asks only for the connectors connections refer to, and the
    tools measured here cannot run any (libcosim 0.0.6 aborts on an ssc:Enumeration
    connector, "Don't know how to handle Enumeration type!"; ecos 0.7.2 reads no FMI 2.0
    Enumeration variable), so an unused one would stop them for nothing."""

    def __init__(self, sc: scenario.Scenario):
        self.of: dict[tuple[str, str], tuple[str, tuple]] = {}   # (comp, var) -> (name, items)
        self.defined: dict[str, tuple] = {}                     # name -> items
        for comp in sc.components:
            for var, (tname, items) in enumerations(comp.fmu_path).items():
                name = tname
                if self.defined.get(name, items) != items:
                    name = f"{comp.name}.{tname}"
                self.defined[name] = items
                self.of[(comp.name, var)] = (name, items)

    def item(self, sc, comp, var: str, value) -> str:
        """The name of the item whose value the scenario gives (refused if none has it)."""
        name, items = self.of[(comp.name, var)]
        for iname, ivalue in items:
            if ivalue == value:
                return iname
        raise ScenarioError(
            f"{sc.path}: components.{comp.name}: {var} = {value!r} is no item of its "
            f"Enumeration type {name!r} (expected one of "
            + ", ".join(f"{n} = {v}" for n, v in items) + "); SSP gives it by item name")

    def block(self, names, indent: str, prefix: str) -> list[str]:
        """The definitions ``names`` as an ``<prefix>:Enumerations`` element (none: [])."""
        if not names:
            return []
        out = [f"{indent}<{prefix}:Enumerations>"]
        for name in names:
            out.append(f"{indent}  <ssc:Enumeration name={quoteattr(name)}>")
            out += [f"{indent}    <ssc:Item name={quoteattr(i)} value=\"{v}\"/>"
                    for i, v in self.defined[name]]
            out.append(f"{indent}  </ssc:Enumeration>")
        out.append(f"{indent}</{prefix}:Enumerations>")
        return out


def parameter_set(comp: scenario.Component, name: str, indent: str, standalone=False,
                  values: dict | None = None, enums: _Enumerations | None = None,
                  sc: scenario.Scenario | None = None) -> str:
    """One ``ssv:ParameterSet``; an Enumeration variable's value is written as
    ``ssv:Enumeration`` with its item's name and its type's name (a standalone .ssv file
    carries the definitions it names in its own ``ssv:Enumerations``, as the standard has
    a name refer to the Enumerations of the file's root element)."""
    ns = "".join(f' xmlns:{k}="{v}"' for k, v in NS.items() if k in ("ssv", "ssc")) \
        if standalone else ""
    lines = [f'{indent}<ssv:ParameterSet version="1.0" name={quoteattr(name)}{ns}>',
             f"{indent}  <ssv:Parameters>"]
    used = []
    for pname, value in (comp.parameters if values is None else values).items():
        if enums is not None and (comp.name, pname) in enums.of:
            ename = enums.of[(comp.name, pname)][0]
            used += [ename] if ename not in used else []
            lines.append(f"{indent}    <ssv:Parameter name={quoteattr(pname)}>"
                         f"<ssv:Enumeration value={quoteattr(enums.item(sc, comp, pname, value))}"
                         f" name={quoteattr(ename)}/></ssv:Parameter>")
            continue
        vtype = _TYPES[comp.variables[pname].type]
        lines.append(f"{indent}    <ssv:Parameter name={quoteattr(pname)}>"
                     f"<ssv:{vtype} value={quoteattr(_value(vtype, value))}/></ssv:Parameter>")
    lines.append(f"{indent}  </ssv:Parameters>")
    if standalone and enums is not None:
        lines += enums.block(used, indent + "  ", "ssv")
    lines.append(f"{indent}</ssv:ParameterSet>")
    return "\n".join(lines)


def study(sc: scenario.Scenario, indent: str) -> list[str]:
    """Our annotation of the study's settings (read by :mod:`master.interop.ssp_import`):
    the scenario's name, base rate (as the scenario gives it: 1 / (1 / rate) may not be
    the rate), controller and algorithm, and its metrics window (s, resolved: a bound the
    scenario gives as a component's parameter is written as its value) with each
    reference signal and the actual signal it is measured against. A scenario without
    metrics has no ``oc:Metrics``: none are measured on import either."""
    attrs = (f'version="{STUDY_VERSION}" scenario={quoteattr(sc.name)} '
             f'rateHz="{float(sc.rate_hz)!r}" algorithm={quoteattr(sc.algorithm)}')
    if sc.controller:
        attrs += f" controller={quoteattr(sc.controller)}"
    head = f'{indent}  <oc:Study xmlns:oc="{STUDY_NS}" {attrs}'
    lines = [f'{indent}<ssc:Annotation type="{STUDY}">']
    if not sc.reference:
        lines.append(head + "/>")
    else:
        lo, hi = sc.window
        lines += [head + ">",
                  f'{indent}    <oc:Metrics start="{float(lo)!r}" stop="{float(hi)!r}">']
        for (rc, rv), (ac, av) in zip(sc.reference, sc.actual):
            lines.append(f"{indent}      <oc:Signal reference={quoteattr(f'{rc}.{rv}')} "
                         f"actual={quoteattr(f'{ac}.{av}')}/>")
        lines += [f"{indent}    </oc:Metrics>", f"{indent}  </oc:Study>"]
    lines.append(f"{indent}</ssc:Annotation>")
    return lines


def ssd(sc: scenario.Scenario, ssv_files: bool = False, all_connectors: bool = True) -> str:
    used = {(c.src, c.src_var) for c in sc.connections} | \
           {(c.dst, c.dst_var) for c in sc.connections}
    enums = _Enumerations(sc)
    named: set[str] = set()       # the Enumerations the connectors name
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<ssd:SystemStructureDescription version="1.0" name=' + quoteattr(sc.name)
           + "".join(f'\n    xmlns:{k}="{v}"' for k, v in NS.items()) + ">",
           f"  <ssd:System name={quoteattr(sc.name)}>",
           "    <ssd:Elements>"]
    for comp in sc.components:
        out.append(f"      <ssd:Component name={quoteattr(comp.name)} "
                   f'type="application/x-fmu-sharedlibrary" '
                   f'source="resources/{comp.name}.fmu">')
        arrays = [v.name for v in comp.variables.values() if v.shape]
        if arrays:
            raise ScenarioError(
                f"{sc.path}: components.{comp.name}.fmu: {comp.label} has FMI 3.0 array "
                f"variables ({', '.join(arrays[:4])}), which SSP 1.0 connectors cannot "
                "describe; export refuses it rather than write connectors the FMU lacks")
        values = _values(sc, comp)
        out.append("        <ssd:Connectors>")
        for v in comp.variables.values():
            if v.causality not in ("input", "output", "parameter") or v.type == "Binary":
                continue              # Binary: never exchanged nor set (scenario checks)
            if (not all_connectors or (comp.name, v.name) in enums.of) \
                    and (comp.name, v.name) not in used and v.name not in values:
                continue      # an Enumeration only where used: see _Enumerations
            if (comp.name, v.name) in enums.of:
                named.add(enums.of[(comp.name, v.name)][0])
            typed = (f"<ssc:Enumeration name={quoteattr(enums.of[(comp.name, v.name)][0])}/>"
                     if (comp.name, v.name) in enums.of else f"<ssc:{_TYPES[v.type]}/>")
            out.append(f"          <ssd:Connector name={quoteattr(v.name)} "
                       f'kind="{v.causality}">{typed}</ssd:Connector>')
        out.append("        </ssd:Connectors>")
        if values:
            out.append("        <ssd:ParameterBindings>")
            if ssv_files:
                out.append(f'          <ssd:ParameterBinding source="resources/{comp.name}.ssv"/>')
            else:
                out.append("          <ssd:ParameterBinding>")
                out.append("            <ssd:ParameterValues>")
                out.append(parameter_set(comp, PARAMETER_SET, " " * 14, values=values,
                                         enums=enums, sc=sc))
                out.append("            </ssd:ParameterValues>")
                out.append("          </ssd:ParameterBinding>")
            out.append("        </ssd:ParameterBindings>")
        if comp.every > 1:   # multi-rate: libcosim reads this hint (ecos' SSP loader ignores it)
            out.append("        <ssd:Annotations>")
            out.append('          <ssc:Annotation type="com.opensimulationplatform">')
            out.append(f'            <osp:StepSizeHint value="{comp.every * sc.step!r}"/>')
            out.append("          </ssc:Annotation>")
            out.append("        </ssd:Annotations>")
        out.append("      </ssd:Component>")
    out.append("    </ssd:Elements>")
    out.append("    <ssd:Connections>")
    for c in sc.connections:
        ends = (enums.of.get((c.src, c.src_var)), enums.of.get((c.dst, c.dst_var)))
        if all(ends) and ends[0][1] != ends[1][1]:
            raise ScenarioError(
                f"{sc.path}: connections: {c.src}.{c.src_var} -> {c.dst}.{c.dst_var} joins "
                f"the Enumeration types {ends[0][0]!r} and {ends[1][0]!r}, whose items differ: "
                "a tool may pass the item's name where this master passes its number, so "
                "export refuses it")
        head = (f"      <ssd:Connection startElement={quoteattr(c.src)} "
                f"startConnector={quoteattr(c.src_var)} endElement={quoteattr(c.dst)} "
                f"endConnector={quoteattr(c.dst_var)}")
        if not c.transformed:
            out.append(head + "/>")
            continue
        out.append(head + ">")
        if c.mapping:
            kind = "Boolean" if isinstance(c.mapping[0][0], bool) else "Integer"
            out.append(f"        <ssc:{kind}MappingTransformation>")
            for a, b in c.mapping:
                out.append(f'          <ssc:MapEntry source="{_value(kind, a)}" '
                           f'target="{_value(kind, b)}"/>')
            out.append(f"        </ssc:{kind}MappingTransformation>")
        else:
            out.append(f'        <ssc:LinearTransformation factor="{c.factor!r}" '
                       f'offset="{c.offset!r}"/>')
        out.append("      </ssd:Connection>")
    out.append("    </ssd:Connections>")
    out.append("  </ssd:System>")
    # after the system, as SSP 1.0 orders the root's children
    out += enums.block([n for n in enums.defined if n in named], "  ", "ssd")
    out.append(f'  <ssd:DefaultExperiment startTime="{float(sc.start_time)!r}" '
               f'stopTime="{sc.stop_time!r}">')
    out.append("    <ssd:Annotations>")
    out.append('      <ssc:Annotation type="com.opensimulationplatform">')
    out.append(f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{sc.step!r}"/>'
               "</osp:Algorithm>")
    out.append("      </ssc:Annotation>")
    out += study(sc, " " * 6)
    out.append("    </ssd:Annotations>")
    out.append("  </ssd:DefaultExperiment>")
    out.append("</ssd:SystemStructureDescription>")
    return "\n".join(out) + "\n"


def export(sc: scenario.Scenario, out_path, ssv_files: bool = False,
           all_connectors: bool = True, fmu_dir: Path = build.DEFAULT_OUT,
           report=None) -> Path:
    """Write the scenario's system as an .ssp package at out_path; returns the path. A
    library component's FMU is the one of its flavour (built first if need be;
    ``report(text)`` hears of a flavour that cannot be had)."""
    from master.cosim import kinds

    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    text = ssd(sc, ssv_files, all_connectors)     # refuses what SSP cannot say, first
    enums = _Enumerations(sc)
    ssvs = {comp.name: parameter_set(comp, PARAMETER_SET, "", True, values, enums, sc)
            for comp in sc.components for values in [_values(sc, comp)]
            if ssv_files and values}                  # refused (an item) before writing
    with zipfile.ZipFile(out_path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", text)
        for comp in sc.components:
            fmu = comp.fmu_path or kinds.library_of(comp.kind).fmu(
                comp.kind, fmu_dir, comp.flavour, report)
            # FMUs are stored uncompressed: they are zips already
            z.write(fmu, f"resources/{comp.name}.fmu", compress_type=zipfile.ZIP_STORED)
            if comp.name in ssvs:
                z.writestr(f"resources/{comp.name}.ssv",
                           '<?xml version="1.0" encoding="UTF-8"?>\n' + ssvs[comp.name] + "\n")
    return out_path
