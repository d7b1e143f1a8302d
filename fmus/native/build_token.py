"""The token of a native plant FMU (its FMI 2.0 GUID, its FMI 3.0 instantiationToken), which names the
sources of a build, and the staleness check of a built FMU against it.
"""
from __future__ import annotations

import hashlib
import uuid
import xml.etree.ElementTree as ET

from .compile_and_zip import CFLAGS, c_files
from .model_description import model_description


def token(model: str) -> str:
    """A GUID that changes whenever the sources, the variables or the flags change: a UUID 5 of the
    SHA-256 of ``model``'s modelDescription.xml (empty token), the C flags and every C source and header."""
    h = hashlib.sha256()
    h.update(model_description(model, "").encode())
    h.update(" ".join(CFLAGS).encode())
    for f in c_files():
        h.update(f.read_bytes())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"delta-cosim:{model}:{h.hexdigest()}")) + "}"


def is_current(model: str, description: bytes) -> bool:
    """True when a built FMU's modelDescription.xml carries the token the current sources give
    (the token covers the C sources, the variables table and the flags)."""
    try:
        root = ET.fromstring(description)
    except ET.ParseError:
        return False
    return (root.get("guid") or root.get("instantiationToken")) == token(model)
