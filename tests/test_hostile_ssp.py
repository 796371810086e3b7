"""SSP packages wrong in their units, maps and values: each refused by ``import`` (the CLI
and ``master.interop.ssp_import.read``) in one line naming the package, the member file
that is wrong (SystemStructure.ssd or an .ssv it binds) and the element or attribute,
exit 2, nothing written. A value is never converted into a type its variable does not
have (a Boolean with a unit became 0.001 in a Real parameter)."""
from __future__ import annotations

from pathlib import Path

import pytest

from master.cosim.errors import ScenarioError
from master.interop import ssp_import

from c_fmus import build_probe
from test_hostile_inputs import assert_refused, cli, zip_with

SSD_NS = ('xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')
UNITS = ('<ssd:Units><ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit>'
         '<ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit></ssd:Units>')


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> bytes:
    """The c_probe FMU's bytes (its parameter bias is a Real)."""
    return build_probe(tmp_path_factory.mktemp("probe"), "plain").read_bytes()


def parameter_set(values: str, units: str = "") -> str:
    return (f'<ssv:ParameterSet version="1.0" name="p" {SSD_NS}>{units}<ssv:Parameters>'
            f'{values}</ssv:Parameters></ssv:ParameterSet>')


def package(tmp: Path, probe: bytes, *, units: str = UNITS, values: str = "",
            ssv: str | None = None, transformation: str = "") -> Path:
    """A package of two probes a -> b: ``values`` bound inline to b (or ``ssv`` as the
    file b.ssv), ``transformation`` on the connection, ``units`` in the SSD."""
    connector = ('<ssd:Connectors><ssd:Connector name="y" kind="output"><ssc:Real/>'
                 '</ssd:Connector><ssd:Connector name="u" kind="input"><ssc:Real/>'
                 '</ssd:Connector><ssd:Connector name="bias" kind="parameter"><ssc:Real '
                 'unit="m"/></ssd:Connector></ssd:Connectors>')
    if ssv is not None:
        binding = ('<ssd:ParameterBindings><ssd:ParameterBinding source="b.ssv"/>'
                   '</ssd:ParameterBindings>')
    elif values:
        binding = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                   f'{parameter_set(values)}</ssd:ParameterValues></ssd:ParameterBinding>'
                   '</ssd:ParameterBindings>')
    else:
        binding = ""
    ssd = (f'<?xml version="1.0"?><ssd:SystemStructureDescription version="1.0" name="s" '
           f'{SSD_NS}><ssd:System name="s"><ssd:Elements>'
           f'<ssd:Component name="a" source="resources/p.fmu">{connector}</ssd:Component>'
           f'<ssd:Component name="b" source="resources/p.fmu">{connector}{binding}'
           '</ssd:Component></ssd:Elements><ssd:Connections><ssd:Connection '
           'startElement="a" startConnector="y" endElement="b" endConnector="u">'
           f'{transformation}</ssd:Connection></ssd:Connections></ssd:System>{units}'
           '<ssd:DefaultExperiment startTime="0" stopTime="0.2"/>'
           '</ssd:SystemStructureDescription>')
    files = {"SystemStructure.ssd": ssd, "resources/p.fmu": probe}
    if ssv is not None:
        files["b.ssv"] = ssv
    return zip_with(tmp / "s.ssp", files)


CASES = {
    "half exponent": (dict(units=UNITS.replace('m="1" factor', 'm="0.5" factor')),
                      "SystemStructure.ssd", "unit 'mm': ssc:BaseUnit m='0.5': expected an "
                      "integer exponent"),
    "map entry without source": (dict(transformation=(
        '<ssc:IntegerMappingTransformation><ssc:MapEntry target="2"/>'
        '</ssc:IntegerMappingTransformation>')), "SystemStructure.ssd",
        "ssc:IntegerMappingTransformation: ssc:MapEntry has no source"),
    "boolean map entry without target": (dict(transformation=(
        '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true"/>'
        '</ssc:BooleanMappingTransformation>')), "SystemStructure.ssd",
        "ssc:BooleanMappingTransformation: ssc:MapEntry has no target"),
    "string with a unit": (dict(values='<ssv:Parameter name="bias"><ssv:String value="x" '
                                       'unit="mm"/></ssv:Parameter>'), "SystemStructure.ssd",
                           "parameter 'bias': ssv:String unit='mm': only an ssv:Real value "
                           "has a unit"),
    "boolean with a unit": (dict(values='<ssv:Parameter name="bias"><ssv:Boolean value="true" '
                                        'unit="mm"/></ssv:Parameter>'), "SystemStructure.ssd",
                            "parameter 'bias': ssv:Boolean unit='mm': only an ssv:Real value "
                            "has a unit"),
    "boolean for a real": (dict(values='<ssv:Parameter name="bias"><ssv:Boolean '
                                       'value="true"/></ssv:Parameter>'), "SystemStructure.ssd",
                           "parameter 'bias': an ssv:Boolean value for a Real variable"),
    "boolean for a real in an ssv": (dict(ssv=parameter_set(
        '<ssv:Parameter name="bias"><ssv:Boolean value="true"/></ssv:Parameter>')), "b.ssv",
        "parameter 'bias': an ssv:Boolean value for a Real variable"),
    "half exponent in an ssv": (dict(ssv=parameter_set(
        '<ssv:Parameter name="bias"><ssv:Real value="1" unit="mm"/></ssv:Parameter>',
        '<ssv:Units><ssc:Unit name="mm"><ssc:BaseUnit m="1.5"/></ssc:Unit></ssv:Units>')),
        "b.ssv", "unit 'mm': ssc:BaseUnit m='1.5': expected an integer exponent"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_wrong_package_is_one_line_naming_its_member(probe, tmp_path, case):
    """Each was a traceback, or (a Boolean for a Real) a silent 1.0 or 0.001."""
    spec, member, needle = CASES[case]
    pkg = package(tmp_path, probe, **spec)
    res = cli("import", str(pkg), "--step", "0.1", "--out", str(tmp_path / "out"))
    assert_refused(res, f"{pkg}: {member}: ", needle)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError, match="expected|has no|only an|value for"):
        ssp_import.read(pkg, tmp_path / "unpacked", step=0.1)


def test_a_real_with_a_unit_is_still_converted(probe, tmp_path):
    """The refusals leave the conversion they guard: 2 mm into bias (in m) is 0.002."""
    pkg = package(tmp_path, probe, values='<ssv:Parameter name="bias"><ssv:Real value="2" '
                                          'unit="mm"/></ssv:Parameter>')
    raw, _ = ssp_import.read(pkg, tmp_path / "unpacked", step=0.1)
    assert raw["components"]["b"]["parameters"] == {"bias": pytest.approx(0.002, rel=1e-15)}
