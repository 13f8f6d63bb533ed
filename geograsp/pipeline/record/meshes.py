"""Robot meshes the Rerun 0.41 viewer cannot import, converted at record time.

The viewer's COLLADA importer reads ``<triangles>`` only: a ``.dae`` whose primitives are
``<polylist>`` or ``<polygons>`` (Blender's export: every Baxter arm link, its head and its
pedestal) is dropped with "<instance_geometry> references unknown geometry …", and the robot is
drawn without those links. Such meshes are converted to binary glTF with trimesh (pycollada
reads the file) and the URDF handed to Rerun's importer is a copy naming the converted files.

A COLLADA file that declares ``<up_axis>Y_UP</up_axis>`` (or ``X_UP``) is converted too: the
viewer turns it to its Z-up world, while URDF tools take the vertices as they are (Baxter's
torso, ``torso/base_link.DAE``, is authored Z-up and tagged Y-up: the viewer drew it lying on
its back behind the arms, the head floating above the pedestal). trimesh ignores the tag, so
the GLB keeps the vertices as written, which is how Pinocchio and coal load the file (checked
on the torso: the same bounds from coal's loader and from trimesh). Every other mesh (STL, OBJ,
Z-up triangle COLLADA) is left to the importer as it is.
"""

from __future__ import annotations

import contextlib
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

_UNSUPPORTED = (b"<polylist", b"<polygons")
_TURNED = re.compile(rb"<up_axis>\s*[XY]_UP\s*</up_axis>")


def _resolve(filename: str, urdf_dir: Path, package_dirs: Sequence[str]) -> Path | None:
    """The file a URDF mesh ``filename`` names (``package://``, ``file://``, absolute or
    relative to the URDF), or None if it is not found."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        for d in package_dirs:
            p = Path(d) / rest
            if p.is_file():
                return p
        return None
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    p = Path(filename)
    p = p if p.is_absolute() else urdf_dir / p
    return p if p.is_file() else None


def needs_conversion(path: Path) -> bool:
    """A COLLADA file with primitives the viewer's importer skips (``<polylist>``,
    ``<polygons>``), or with an up axis other than Z, which it would turn (module docstring)."""
    if path.suffix.lower() != ".dae":
        return False
    try:
        data = path.read_bytes()
    except OSError:
        return False
    return any(tag in data for tag in _UNSUPPORTED) or _TURNED.search(data) is not None


@lru_cache(maxsize=128)
def _glb(path: str, mtime_ns: int) -> bytes:
    """Binary glTF of a mesh file (cached per process, keyed by the file's mtime)."""
    import trimesh

    scene: Any = trimesh.load(path, force="scene")
    return bytes(scene.export(file_type="glb"))


def viewer_urdf(urdf: Path, package_dirs: Sequence[str], workdir: Path) -> tuple[Path, int]:
    """The URDF to give Rerun's importer, and how many meshes were converted: ``urdf`` itself
    when the viewer imports all its meshes, else a copy in ``workdir`` whose unsupported
    COLLADA meshes point to GLB conversions written next to it (other relative paths made
    absolute). A mesh that fails to convert is left as it was."""
    try:
        tree = ET.parse(urdf)
    except (ET.ParseError, OSError):
        return urdf, 0
    meshes = tree.getroot().findall(".//geometry/mesh")
    converted: dict[Path, Path] = {}
    changed = 0
    for m in meshes:
        name = m.get("filename", "")
        src = _resolve(name, urdf.parent, package_dirs)
        if src is None:
            continue
        if src not in converted and needs_conversion(src):
            out = workdir / f"mesh_{len(converted):03d}_{src.stem}.glb"
            with contextlib.suppress(Exception):  # unreadable: the importer warns as before
                out.write_bytes(_glb(str(src), src.stat().st_mtime_ns))
                converted[src] = out
        if src in converted:
            m.set("filename", f"file://{converted[src]}")
            changed += 1
        elif not name.startswith("package://") and not os.path.isabs(name.removeprefix("file://")):
            m.set("filename", f"file://{src.resolve()}")
    if not changed:
        return urdf, 0
    out_urdf = workdir / urdf.name
    tree.write(out_urdf, encoding="utf-8", xml_declaration=True)
    return out_urdf, changed
