"""SUMO's XML inputs, plain or gzipped: SUMO reads ``*.xml.gz`` nets, routes and additionals
(OSM imports and calibrated scenarios often ship so), so the testbed reads them too."""

from __future__ import annotations

import gzip
import xml.etree.ElementTree as ET
from pathlib import Path

_GZIP_MAGIC = b"\x1f\x8b"


def parse_xml(path: Path | str) -> ET.ElementTree[ET.Element]:
    """ElementTree of an XML file, gunzipped when it is gzip (by content, not by name)."""
    with open(path, "rb") as fh:
        gzipped = fh.read(2) == _GZIP_MAGIC
    if gzipped:
        with gzip.open(path, "rb") as fh:
            return ET.parse(fh)
    return ET.parse(path)


def plain_name(name: str) -> str:
    """A file name for the plain XML copy of ``name`` (``.gz`` dropped)."""
    return name[: -len(".gz")] if name.endswith(".gz") else name
