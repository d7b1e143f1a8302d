"""What SSP 1.0 archives hold, shared by the export (:mod:`orchestrator.tools.ssp_export`) and the reader
(:mod:`orchestrator.system.ssp_read`): the namespaces and the connection our master's port maps amount to."""
from .ports import Port


NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "dc": "urn:delta-cosim:ssp:1",
}
"""The prefixes are written literally: libcosim's parser (boost property_tree) matches ``ssd:``, ``ssc:``,
``ssv:`` and ``osp:`` as text, not by namespace."""
OSP = "com.opensimulationplatform"
DC = NAMESPACES["dc"]
OURS = "org.delta-cosim"
"""The type of our annotations, and their namespace."""

def port_named(ports: dict, name: str) -> Port:
    """The port ``name`` of an FMU's port map, or the identity port of that name (an FMU without a map)."""
    return ports.get(name) or Port(name, name)


def connection(ports: dict, ia: str, x: str, ib: str, y: str, transform=None) -> tuple:
    """(start element, start connector, end element, end connector, (factor, offset) or None).

    Our master reads SI = s_a * a + o_a from the source and writes b = (SI - o_b) / s_b, so
    b = (s_a / s_b) * a + (o_a - o_b) / s_b: SSP's LinearTransformation from source to target.
    With the connection's own transformation SI_b = F * SI_a + O (``transform``: (F, O)),
    b = (F s_a / s_b) * a + (F o_a + O - o_b) / s_b."""
    pa, pb = port_named(ports[ia], x), port_named(ports[ib], y)
    if transform is None:
        factor, offset = pa.scale / pb.scale, (pa.offset - pb.offset) / pb.scale
    else:
        f, o = transform
        factor, offset = f * pa.scale / pb.scale, (f * pa.offset + o - pb.offset) / pb.scale
    return ia, pa.name, ib, pb.name, None if (factor == 1.0 and offset == 0.0) else (factor, offset)
