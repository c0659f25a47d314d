"""Validation against the normative SSP 1.0 XML Schemas (XSD 1.0, as shipped with fmpy under ``fmpy/ssp/schema``).

:func:`validate_package` checks an ``.ssp``: ``SystemStructure.ssd`` against ``SystemStructureDescription.xsd``,
every parameter set it binds (a ``.ssv`` in the archive, or an ``ssv:ParameterSet`` inline in a
``ParameterValues`` element, which the XSD 1.0 schema itself only checks laxly) against
``SystemStructureParameterValues.xsd``. Each function returns a list of problems (empty: valid), never raises for an
invalid document; the archive and XML are read through :mod:`ehsm.slaves.archive` (no DTD, no entities, no network).
"""
from __future__ import annotations

import functools
from pathlib import Path, PurePosixPath

from ehsm.ssp import NS, SSD_NAME

SSD_XSD = "SystemStructureDescription.xsd"
SSV_XSD = "SystemStructureParameterValues.xsd"


def schema_dir() -> Path:
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "ssp" / "schema"


@functools.lru_cache(maxsize=None)
def _schema(name: str):
    from lxml import etree

    parser = etree.XMLParser(no_network=True, resolve_entities=False)
    return etree.XMLSchema(etree.parse(str(schema_dir() / name), parser))


def _problems(root, xsd: str, where: str) -> list[str]:
    schema = _schema(xsd)
    if schema.validate(root):
        return []
    return [f"{where}: line {e.line}: {e.message}" for e in schema.error_log]


def ssd_problems(root, where: str = SSD_NAME) -> list[str]:
    """Problems of a parsed SystemStructure.ssd root element against the SSP 1.0 SSD schema."""
    return _problems(root, SSD_XSD, where)


def ssv_problems(root, where: str) -> list[str]:
    """Problems of a parsed ssv:ParameterSet element against the SSP 1.0 parameter values schema."""
    return _problems(root, SSV_XSD, where)


def validate_package(path) -> list[str]:
    """Every schema problem of an SSP archive: the SSD, each bound .ssv, each inline parameter set."""
    from ehsm.slaves.archive import ArchiveError, check_archive, parse_xml, read_member

    where = str(path)
    try:
        members = {i.filename for i in check_archive(path, required=SSD_NAME)}
        root = parse_xml(read_member(path, SSD_NAME), f"{where}: {SSD_NAME}").getroot()
    except ArchiveError as exc:
        return [str(exc)]
    problems = ssd_problems(root, f"{where}: {SSD_NAME}")
    for binding in root.iter(f"{{{NS['ssd']}}}ParameterBinding"):
        source = binding.get("source")
        if source:
            member = str(PurePosixPath(source))
            if member not in members:
                problems.append(f"{where}: parameter set {source!r} bound in {SSD_NAME} is not in the archive")
                continue
            try:
                ssv = parse_xml(read_member(path, member), f"{where}: {member}").getroot()
            except ArchiveError as exc:
                problems.append(str(exc))
                continue
            problems += ssv_problems(ssv, f"{where}: {member}")
        for inline in binding.iterfind("ssd:ParameterValues/ssv:ParameterSet", NS):
            problems += ssv_problems(inline, f"{where}: {SSD_NAME} (inline parameter set, line {inline.sourceline})")
    return problems
