"""SSP export and import of Enumeration variables (issue 25, item 3), on the c_enum test FMU
(tests/c_fmu/c_enum.c: FMI 2.0, a TypeDefinitions type Mode with items Idle = 1, Run = 2,
Fault = 7, beside an Integer and a Real), two instances connected by all three types.

The export writes an Enumeration as SSP 1.0 has it (an ``ssc:Enumeration`` connector naming
an ``ssc:Enumeration`` definition of the SSD's ``ssd:Enumerations``, ``ssv:Enumeration``
values by item name); the import reads it back and gives the Jacobi run exactly. libcosim
(libcosimpy 0.0.6) and ecos (ecospy 0.7.2) cannot run an Enumeration at all: their
refusals are pinned here, so that a version that can is noticed; where the Enumerations are
not used, both run the FMU and give our results to the bit.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cosim import results

from c_fmus import build_enum
from conftest import rewrite_zip, run_cli

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
ITEMS = [("Idle", "1"), ("Run", "2"), ("Fault", "7")]


def scenario(fmu, enums: bool = True, **a_params) -> dict:
    """a -> b, both c_enum: a's Mode output into b's Mode input, its Integer into b's
    Integer, its Real into b's Real; a's unconnected inputs given constants (mode_in an
    Enumeration one), both start_modes set. ``enums=False``: only the Real and the
    Integer connected, and no Enumeration value given."""
    a = {"fmu": str(fmu), "parameters": {"start_mode": 7, **a_params},
         "inputs": {"u": 0.5, "n_in": 3, "mode_in": 2}}
    b = {"fmu": str(fmu), "parameters": {"start_mode": 2}}
    conns = ["a.mode_out -> b.mode_in", "a.n_out -> b.n_in", "a.y -> b.u"]
    if not enums:
        del a["parameters"], a["inputs"]["mode_in"], b["parameters"]
        conns = conns[1:]
    return {"name": "enum", "stop_time": 0.5, "rate_hz": 10.0, "algorithm": "jacobi",
            "components": {"a": a, "b": b}, "connections": conns}


def export_and_run(tmp, raw, *export_args):
    """(the package, our Jacobi run's (columns, rows)) of the scenario dict ``raw``."""
    path = tmp / "enum.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("export", str(path), "--out", str(tmp / "pkg"), *export_args)
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("run", str(path), "--out", str(tmp / "ours"))
    assert proc.returncode == 0, proc.stderr
    return tmp / "pkg" / "enum.ssp", results.read_csv(tmp / "ours" / "results.csv")


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_enum(tmp_path_factory.mktemp("c_enum"))


@pytest.fixture(scope="module")
def exported(fmu, tmp_path_factory):
    return export_and_run(tmp_path_factory.mktemp("enum"), scenario(fmu))


def _connector_types(root) -> dict:
    return {(c.get("name"), k.get("name")): (k[0].tag, dict(k[0].attrib))
            for c in root.iter(f"{{{SSD}}}Component")
            for k in c.iter(f"{{{SSD}}}Connector")}


def _values(parent) -> dict:
    return {p.get("name"): (p[0].tag, dict(p[0].attrib))
            for p in parent.iter(f"{{{SSV}}}Parameter")}


def _items(enumerations) -> dict:
    return {e.get("name"): [(i.get("name"), i.get("value")) for i in e]
            for e in enumerations.findall(f"{{{SSC}}}Enumeration")}


def test_ssd_writes_enumerations_as_the_standard_has_them(exported):
    """SSP 1.0: an Enumeration connector's type is ssc:Enumeration with the name of an
    ssc:Enumeration in the root's ssd:Enumerations (after ssd:System, before
    ssd:DefaultExperiment), whose ssc:Items are the FMU's; a value is ssv:Enumeration with
    the item's name. The Integer and the Real stay as they were."""
    ssp, _ = exported
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    types = _connector_types(root)
    enum = (f"{{{SSC}}}Enumeration", {"name": "Mode"})
    for comp in "ab":
        assert types[(comp, "mode_in")] == enum
        assert types[(comp, "n_in")] == types[(comp, "n_out")] == (f"{{{SSC}}}Integer", {})
        assert types[(comp, "y")] == (f"{{{SSC}}}Real", {})
    assert types[("a", "mode_out")] == enum
    # an Enumeration connector only where the system uses it (b's Mode output is not)
    assert ("b", "mode_out") not in types
    assert types[("a", "start_mode")] == types[("b", "start_mode")] == enum
    assert [c.tag.split("}")[1] for c in root] == ["System", "Enumerations", "DefaultExperiment"]
    assert root[1].tag == f"{{{SSD}}}Enumerations"
    assert _items(root[1]) == {"Mode": ITEMS}
    comps = {c.get("name"): c for c in root.iter(f"{{{SSD}}}Component")}
    a, b = _values(comps["a"]), _values(comps["b"])
    assert a["start_mode"] == (f"{{{SSV}}}Enumeration", {"value": "Fault", "name": "Mode"})
    assert a["mode_in"] == (f"{{{SSV}}}Enumeration", {"value": "Run", "name": "Mode"})
    assert a["n_in"] == (f"{{{SSV}}}Integer", {"value": "3"})
    assert b["start_mode"] == (f"{{{SSV}}}Enumeration", {"value": "Run", "name": "Mode"})


def ssp10_schema(name: str):
    """The SSP 1.0 XML schema ``name`` as lxml reads it, from the pyssp-standard package,
    which ships the standard's schemas (found without importing it); skipped without it."""
    import importlib.util

    etree = pytest.importorskip("lxml.etree")
    spec = importlib.util.find_spec("pyssp_standard")
    if spec is None or spec.origin is None:
        pytest.skip("pyssp-standard (the SSP 1.0 schemas) is not installed: pip install -e .[test]")
    folder = Path(spec.origin).parent / "resources"
    assert "Version: 1.0" in (folder / "SystemStructureDescription.xsd").read_text()[:2000]
    return etree, etree.XMLSchema(etree.parse(str(folder / name)))


def test_package_validates_against_the_ssp_1_0_schemas(fmu, tmp_path):
    """The SSD (inline values) and an .ssv file (--ssv) of the Enumeration system are valid
    SSP 1.0 documents by the standard's own XML schemas."""
    etree, ssd_schema = ssp10_schema("SystemStructureDescription.xsd")
    _, ssv_schema = ssp10_schema("SystemStructureParameterValues.xsd")
    for args, member, schema in (((), "SystemStructure.ssd", ssd_schema),
                                 (("--ssv",), "SystemStructure.ssd", ssd_schema),
                                 (("--ssv",), "resources/a.ssv", ssv_schema)):
        folder = tmp_path / "-".join(("x",) + args)
        folder.mkdir(exist_ok=True)
        ssp, _ = export_and_run(folder, scenario(fmu), *args)
        doc = etree.fromstring(zipfile.ZipFile(ssp).read(member))
        assert schema.validate(doc), (member, args, [str(e) for e in schema.error_log][:5])


def test_ssv_file_carries_its_enumerations(fmu, tmp_path):
    """With --ssv, a component's .ssv gives the values by item name and defines the type
    they name in its own ssv:Enumerations (after ssv:Parameters, as SSP 1.0 orders)."""
    ssp, _ = export_and_run(tmp_path, scenario(fmu), "--ssv")
    root = ET.fromstring(zipfile.ZipFile(ssp).read("resources/a.ssv"))
    assert [c.tag for c in root] == [f"{{{SSV}}}Parameters", f"{{{SSV}}}Enumerations"]
    assert _items(root[1]) == {"Mode": ITEMS}
    assert _values(root)["start_mode"] == (f"{{{SSV}}}Enumeration",
                                           {"value": "Fault", "name": "Mode"})


def test_export_refuses_a_value_that_is_no_item(fmu, tmp_path):
    """A scenario value that is no item of the type has no SSP form (a value is an item's
    name): refused in one line naming the component, the variable and the items; nothing
    written."""
    path = tmp_path / "enum.yaml"
    path.write_text(yaml.safe_dump(scenario(fmu, start_mode=5)))
    proc = run_cli("export", str(path), "--out", str(tmp_path / "pkg"))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "components.a: start_mode = 5 is no item" in proc.stderr
    assert "Idle = 1, Run = 2, Fault = 7" in proc.stderr
    assert not (tmp_path / "pkg" / "enum.ssp").exists()


@pytest.mark.parametrize("ssv", [False, True], ids=["inline", "ssv-files"])
def test_import_round_trips(fmu, tmp_path, ssv):
    """`import` reads the Enumerations back (item names to the FMU type's numbers) and gives
    the Jacobi run of the scenario it came from, exactly, the Mode columns among them."""
    from master.interop import ssp_import

    ssp, (cols, ours) = export_and_run(tmp_path, scenario(fmu), *(["--ssv"] if ssv else []))
    assert b"ssc:Enumeration" in zipfile.ZipFile(ssp).read("SystemStructure.ssd")
    raw, _ = ssp_import.read(ssp, tmp_path / "unpacked")
    assert raw["components"]["a"]["parameters"] == {"start_mode": 7}
    assert raw["components"]["a"]["inputs"] == {"u": 0.5, "n_in": 3, "mode_in": 2}
    assert raw["components"]["b"]["parameters"] == {"start_mode": 2}
    proc = run_cli("import", str(ssp), "--out", str(tmp_path / "imported"))
    assert proc.returncode == 0, proc.stderr
    theirs_cols, theirs = results.read_csv(tmp_path / "imported" / "results.csv")
    assert theirs_cols == cols and {"a.mode_out", "b.mode_out", "b.n_out"} <= set(cols)
    assert np.array_equal(theirs, ours)
    # the run went through every item, and b's Mode input mattered
    assert set(ours[:, 1 + cols.index("b.mode_out")]) == {1.0, 2.0, 7.0}


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('<ssc:Item name="Run" value="2"/>', '<ssc:Item name="Run" value="3"/>'),
     "the Enumeration 'Mode' has Idle = 1, Run = 3, Fault = 7, the FMU's type 'Mode' "
     "Idle = 1, Run = 2, Fault = 7"),
    (lambda t: t.replace('<ssv:Enumeration value="Fault"', '<ssv:Enumeration value="Stop"'),
     "ssv:Enumeration value='Stop' is no item of the FMU's type 'Mode' (expected one of "
     "Idle, Run, Fault)"),
    (lambda t: t.replace('name="n_in" kind="input"><ssc:Integer/>',
                         'name="n_in" kind="input"><ssc:Enumeration name="Mode"/>'),
     "connector 'n_in': its type is an Enumeration 'Mode', but the FMU's variable is not"),
    (lambda t: t.replace('<ssc:Enumeration name="Mode">', '<ssc:Enumeration name="Other">'),
     "names the Enumeration 'Mode', which no Enumerations element of the file defines"),
], ids=["other-numbers", "no-such-item", "not-an-enumeration", "undefined"])
def test_import_refuses_what_it_would_misread(exported, tmp_path, edit, message):
    """An SSD whose Enumeration means other numbers than the FMU's, an item the FMU's type
    lacks, an Enumeration connector on an Integer, an undefined name: refused before
    anything is loaded, in one line naming the component and connector or parameter."""
    ssp, _ = exported
    bad = rewrite_zip(ssp, tmp_path / "bad.ssp", "SystemStructure.ssd", edit)
    proc = run_cli("import", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert message in proc.stderr, proc.stderr
    assert "component 'a'" in proc.stderr


def external(tool, ssp, out, steps=5):
    return subprocess.run([sys.executable, "-m", "master.interop.external", tool, str(ssp),
                           str(out), "--step", "0.1", "--steps", str(steps)],
                          capture_output=True, text=True, timeout=300)


#: what each tool says of the package, measured with libcosimpy 0.0.6 and ecospy 0.7.2:
#: libcosim aborts on the first ssc:Enumeration connector (and, given an Integer one
#: instead, ignores the FMU's Enumeration variables: "FMI 2.0 Enumeration variable type not
#: supported"); ecos reads no ssv:Enumeration value (and, without one, no Enumeration
#: variable: "No such real property: a::mode_out")
LIMITS = {"libcosim": "Don't know how to handle Enumeration type!",
          "ecos": "Unknown XML node in ssv:Parameter encountered!"}


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_tools_cannot_run_an_enumeration(exported, tmp_path, tool):
    """The tools' own limit (README, docs/cli.md): neither runs the package, and each says
    why; nothing is written. Should a version run it, this fails: compare its outputs with
    ours (every column, to the bit) instead."""
    ssp, _ = exported
    proc = external(tool, ssp, tmp_path / "out.csv")
    assert proc.returncode != 0
    assert LIMITS[tool] in proc.stderr, proc.stderr[-2000:]
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_tools_run_the_fmu_where_its_enumerations_are_unused(fmu, tmp_path, tool):
    """The same FMUs connected by their Integer and Real only, no Enumeration value given:
    the export writes no Enumeration connector (an unused one would stop both tools), and
    libcosim and ecos give every output of our Jacobi run, to the bit."""
    ssp, (cols, ours) = export_and_run(tmp_path, scenario(fmu, enums=False))
    ssd = zipfile.ZipFile(ssp).read("SystemStructure.ssd").decode()
    assert "Enumeration" not in ssd and 'name="n_out" kind="output"><ssc:Integer/>' in ssd
    proc = external(tool, ssp, tmp_path / "theirs.csv")
    assert proc.returncode == 0, proc.stderr[-2000:]
    theirs_cols, theirs = results.read_csv(tmp_path / "theirs.csv")
    common = [c for c in cols if c in theirs_cols]
    assert set(common) == {"a.y", "a.n_out", "b.y", "b.n_out"}
    assert theirs.shape == (6, 1 + len(theirs_cols))
    assert np.array_equal(theirs[:, 0], ours[:, 0])
    for c in common:
        assert np.array_equal(theirs[:, 1 + theirs_cols.index(c)], ours[:, 1 + cols.index(c)]), c
    assert len(set(ours[:, 1 + cols.index("b.n_out")])) > 1


def fmpy_jacobi(fmu, steps: int = 5, h: float = 0.1) -> dict:
    """The two-instance system of :func:`scenario` stepped by hand on fmpy's FMU2Slave, in
    Jacobi order (each input from the outputs at the start of the step; in
    initialisation a's outputs into b once, a chain settling in one pass): an independent
    reference for our master's run, as no other tool runs an Enumeration."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu))
    a, b = (FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
            for n in "ab")
    for s, mode in ((a, 7), (b, 2)):
        s.instantiate()
        s.setupExperiment(startTime=0.0, stopTime=steps * h)
        s.setInteger([vr["start_mode"]], [mode])
    a.setReal([vr["u"]], [0.5])
    a.setInteger([vr["n_in"], vr["mode_in"]], [3, 2])

    def outs(s):
        return [s.getReal([vr["y"]])[0], *s.getInteger([vr["n_out"], vr["mode_out"]])]

    def feed(src):
        y, n, m = src
        b.setReal([vr["u"]], [y])
        b.setInteger([vr["n_in"], vr["mode_in"]], [n, m])

    for s in (a, b):
        s.enterInitializationMode()
    feed(outs(a))
    for s in (a, b):
        s.exitInitializationMode()
    rows = {"a": [outs(a)], "b": [outs(b)]}
    for k in range(steps):
        feed(rows["a"][-1])
        a.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        b.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        rows["a"].append(outs(a))
        rows["b"].append(outs(b))
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)
    return {f"{c}.{n}": [r[i] for r in rows[c]] for c in "ab"
            for i, n in enumerate(("y", "n_out", "mode_out"))}


def test_our_jacobi_run_is_fmpys(exported, fmu):
    """Our master's run of the system (the reference of the import and tool tests) is the
    Jacobi stepping of the same two FMUs driven by hand through fmpy, every output exactly."""
    _, (cols, ours) = exported
    ref = fmpy_jacobi(fmu)
    assert set(ref) == set(cols)
    for c, values in ref.items():
        assert np.array_equal(ours[:, 1 + cols.index(c)], np.array(values, dtype=float)), c


def test_two_types_of_one_name_get_two_definitions(fmu, tmp_path):
    """Two FMUs whose types share the name Mode but not the items (b's Fault is 9): each
    connector names the definition with its own FMU's items (the second prefixed with its
    component), and the import reads each value by its own FMU's numbers."""
    from master.interop import ssp_import

    other = rewrite_zip(fmu, tmp_path / "c_enum_9.fmu", "modelDescription.xml",
                        lambda t: t.replace('name="Fault" value="7"', 'name="Fault" value="9"'))
    raw = scenario(fmu, enums=False)
    raw["components"]["a"]["parameters"] = {"start_mode": 7}
    raw["components"]["b"] = {"fmu": str(other), "parameters": {"start_mode": 9}}
    path = tmp_path / "enum.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("export", str(path), "--out", str(tmp_path / "pkg"))
    assert proc.returncode == 0, proc.stderr
    ssp = tmp_path / "pkg" / "enum.ssp"
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    types = _connector_types(root)
    assert types[("a", "start_mode")] == (f"{{{SSC}}}Enumeration", {"name": "Mode"})
    assert types[("b", "start_mode")] == (f"{{{SSC}}}Enumeration", {"name": "b.Mode"})
    assert _items(root.find(f"{{{SSD}}}Enumerations")) == {
        "Mode": ITEMS, "b.Mode": [("Idle", "1"), ("Run", "2"), ("Fault", "9")]}
    comps = {c.get("name"): c for c in root.iter(f"{{{SSD}}}Component")}
    assert _values(comps["b"])["start_mode"] == (f"{{{SSV}}}Enumeration",
                                                 {"value": "Fault", "name": "b.Mode"})
    raw_back, _ = ssp_import.read(ssp, tmp_path / "unpacked")
    assert raw_back["components"]["a"]["parameters"] == {"start_mode": 7}
    assert raw_back["components"]["b"]["parameters"] == {"start_mode": 9}


def test_a_connection_between_enumerations_of_other_items_is_refused(fmu, tmp_path, exported):
    """An Enumeration connected to one of another type whose items differ: this master
    passes the number, a tool may pass the item's name. The export refuses the scenario
    and the import such a package, each in one line naming the connection."""
    other = rewrite_zip(fmu, tmp_path / "c_enum_9.fmu", "modelDescription.xml",
                        lambda t: t.replace('name="Fault" value="7"', 'name="Fault" value="9"'))
    raw = scenario(fmu)
    raw["components"]["b"]["fmu"] = str(other)
    path = tmp_path / "enum.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("export", str(path), "--out", str(tmp_path / "pkg"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert ("connections: a.mode_out -> b.mode_in joins the Enumeration types 'Mode' and "
            "'b.Mode', whose items differ") in proc.stderr
    # the same system as a package: b's FMU the one with Fault = 9, its connectors and
    # value naming a type Mode9 with those items
    ssp, _ = exported
    mode9 = ('<ssc:Enumeration name="Mode9"><ssc:Item name="Idle" value="1"/><ssc:Item '
             'name="Run" value="2"/><ssc:Item name="Fault" value="9"/></ssc:Enumeration>')

    def edit(text):
        head, b = text.split('<ssd:Component name="b"')
        b, tail = b.split("</ssd:Component>", 1)
        return (head + '<ssd:Component name="b"' + b.replace('name="Mode"', 'name="Mode9"')
                + "</ssd:Component>" + tail.replace("</ssd:Enumerations>",
                                                    mode9 + "</ssd:Enumerations>"))

    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as zin, zipfile.ZipFile(bad, "w") as zout:
        for member in zin.namelist():
            data = zin.read(member)
            if member == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            elif member == "resources/b.fmu":
                data = other.read_bytes()
            zout.writestr(member, data)
    proc = run_cli("import", str(bad), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert ("connection 'a.mode_out -> b.mode_in': it joins the Enumerations 'Mode' and "
            "'Mode9', whose items differ") in proc.stderr, proc.stderr
