"""Copies of real FMU files with one thing changed, for tests of how FMUs from elsewhere are handled."""
import xml.etree.ElementTree as ET
import zipfile


def copy_fmu(src, dst, drop=None, edit=None, files=None):
    """Copy the FMU ``src`` to ``dst``, optionally without the variable ``drop``, with ``edit(root)``
    applied to its modelDescription element, or with archive members replaced (``files``:
    {name: bytes, or None to leave the member out}). Returns ``dst``."""
    files = dict(files or {})
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if item.filename in files:
                if files[item.filename] is not None:
                    zout.writestr(item, files[item.filename])
                continue
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml" and (edit or drop):
                root = ET.fromstring(data)
                if edit:
                    edit(root)
                if drop:
                    mv = root.find("ModelVariables")
                    for v in list(mv):
                        if v.get("name") == drop:
                            mv.remove(v)
                    for section in root.find("ModelStructure"):  # indices shift: drop every Unknown
                        for u in list(section):
                            section.remove(u)
                data = ET.tostring(root)
            zout.writestr(item, data)
    return dst
