"""Checks run on every URDF before any parser sees it (Pinocchio's urdfdom, Rerun's importer).

URDFs are treated as untrusted input. A file is accepted only if:

* it is at most :data:`MAX_URDF_BYTES`, decodes as UTF-8 (no NUL bytes, no other declared
  encoding: a UTF-16 file would hide a DTD from a byte scan) and has at most
  :data:`MAX_LINKS` links and joints, :data:`MAX_DOFS` degrees of freedom and
  :data:`MAX_GEOMETRIES` collision and visual elements, counted before Pinocchio sees it;
* it declares no DTD (``<!DOCTYPE``) and no entity (``<!ENTITY``): URDFs never need them, and
  they are how billion-laughs and XXE attacks work, so they are refused rather than expanded;
* it is well-formed XML with a ``<robot>`` root;
* links have unique names, every joint names an existing parent and child, no link has two
  parents, and the joint graph has no cycle;
* joint axes are non-zero and every number in origins, axes, limits, masses and inertias is
  finite;
* every mesh or include path resolves inside the allowed folders (the URDF's folder and its
  package folders, example-robot-data): ``..`` escapes, absolute paths elsewhere and ``file://``
  URIs to other places are refused with the offending path named.

The parse itself uses :mod:`xml.etree.ElementTree` only after the DTD check, so no entity can be
expanded by it either.
"""

from __future__ import annotations

import contextlib
import math
import re
import stat
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from geograsp.errors import RobotError, described

MAX_URDF_BYTES = 4 * 1024 * 1024
"""Bytes a URDF may have: 20 times example-robot-data's largest (tiago_dual, 0.2 MB); a 49 MB
one kept ``analyze --record`` busy 26 s and 600 MB (4 MB: 1.7 s, 260 MB)."""
MAX_LINKS = 500
"""Links (and joints) a URDF may have: real robots have tens to a few hundred; Pinocchio's
parser takes time quadratic in a chain's length (1 s at 1,000 links, 8 s at 2,000) and crashed
at 4,000."""
MAX_GEOMETRIES = 2000
"""Collision and visual elements a URDF may have."""
MAX_DOFS = 100
"""Degrees of freedom a URDF may have: Pinocchio's Data holds second-order derivative tensors
of nv³ entries (0.6 GB at nv = 200); two arms with two 20-joint hands have about 60."""
MAX_MESH_BYTES = 32 * 1024 * 1024
"""Bytes one mesh a URDF references may have (example-robot-data's largest is 28.8 MB, go1's
trunk): a 2 GB sparse file kept Pinocchio's mesh loader busy 15 s and 2.1 GB."""
MAX_MESHES_BYTES = 128 * 1024 * 1024
"""Bytes all the distinct meshes of one URDF may have together."""
_DOFS = {"revolute": 1, "continuous": 1, "prismatic": 1, "planar": 3, "floating": 6}
_DTD = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
_DECLARED = re.compile(rb"""<\?xml[^>]*encoding\s*=\s*["']([^"']+)["']""", re.IGNORECASE)


def _numbers(text: str | None, fld: str, n: int | None = None) -> list[float]:
    if text is None:
        return []
    parts = text.split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise RobotError(fld, text[:60], "numbers") from None
    if n is not None and len(vals) != n:
        raise RobotError(fld, text[:60], f"{n} numbers")
    for v in vals:
        if not math.isfinite(v):
            raise RobotError(fld, text[:60], "finite numbers")
    return vals


def _inside(p: Path, roots: Sequence[Path]) -> bool:
    try:
        rp = p.resolve()
    except (OSError, RuntimeError):
        return False
    return any(rp == r or r in rp.parents for r in roots)


def resolve_resource(uri: str, urdf: Path, package_dirs: Sequence[Path]) -> Path:
    """Resolve a mesh/include reference of a URDF to a path inside the allowed folders.

    ``package://pkg/rest`` is looked up in each package folder (``<dir>/pkg/rest``, which must
    stay inside ``<dir>``); ``file://`` and plain paths must lie inside the URDF's own folder or
    example-robot-data.

    Raises:
        RobotError: the reference leaves the allowed folders (the file and path are named).
    """
    fld = f"{urdf.name}: mesh"
    if uri.startswith("package://"):
        rest = uri[len("package://") :]
        if ".." in Path(rest).parts:
            raise RobotError(fld, uri, "a package path without '..'")
        for d in package_dirs:
            cand = Path(d) / rest
            if cand.exists() and _inside(cand, [Path(d).resolve()]):
                return cand.resolve()
        # an unresolved package path is not an escape: the loader reports it as missing
        return (Path(package_dirs[0]) / rest) if package_dirs else Path(rest)
    roots = [urdf.parent.resolve()]
    with contextlib.suppress(ImportError, OSError):
        from geograsp.model.erd import erd_share_dir

        roots.append(erd_share_dir())
    path = uri[len("file://") :] if uri.startswith("file://") else uri
    cand = Path(path) if Path(path).is_absolute() else urdf.parent / path
    if not _inside(cand, roots):
        raise RobotError(
            fld, uri, "a path inside the URDF's folder, its package folders or example-robot-data"
        )
    return cand.resolve()


def check_urdf(path: Path, package_dirs: Sequence[Path] = ()) -> None:
    """Validate a URDF file (see the module docstring) before it is parsed for real.

    Raises:
        RobotError: the first problem found, naming the file and what was expected.
    """
    name = path.name
    try:
        size = path.stat().st_size
    except OSError:
        raise RobotError("robot.urdf", str(path), "an existing URDF file") from None
    if size > MAX_URDF_BYTES:
        raise RobotError(
            "robot.urdf", described(f"{name} ({size} bytes)"), f"at most {MAX_URDF_BYTES} bytes"
        )
    with path.open("rb") as fh:  # at most the limit, even if the file grows meanwhile
        data = fh.read(MAX_URDF_BYTES + 1)
    if len(data) > MAX_URDF_BYTES:
        raise RobotError(
            "robot.urdf", described(f"{name} (grew)"), f"at most {MAX_URDF_BYTES} bytes"
        )
    declared = _DECLARED.search(data[:200])
    if b"\x00" in data or (
        declared is not None and declared.group(1).lower() not in (b"utf-8", b"utf8", b"ascii")
    ):
        raise RobotError("robot.urdf", name, "a UTF-8 XML file")
    if _DTD.search(data):
        raise RobotError(
            "robot.urdf",
            name,
            "a URDF without DTD or entity declarations (refused, never expanded)",
        )
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        raise RobotError("robot.urdf", name, "a UTF-8 XML file") from None
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        raise RobotError("robot.urdf", described(f"{name}: {e}"[:120]), "well-formed XML") from None
    if root.tag != "robot":
        # the tag is not quoted: the file may be any XML (a secret's content)
        raise RobotError(
            "robot.urdf", described(f"{name}: another root element"), "a <robot> root element"
        )
    for what, n, cap in (
        ("links", len(root.findall("link")), MAX_LINKS),
        ("joints", len(root.findall("joint")), MAX_LINKS),
        (
            "collision and visual elements",
            sum(1 for e in root.iter() if e.tag in ("collision", "visual")),
            MAX_GEOMETRIES,
        ),
        (
            "degrees of freedom",
            sum(_DOFS.get(str(j.get("type")), 0) for j in root.findall("joint")),
            MAX_DOFS,
        ),
    ):
        if n > cap:
            raise RobotError(
                "robot.urdf", described(f"{name}: {n} {what}"), f"at most {cap} {what}"
            )
    links: set[str] = set()
    meshes: set[Path] = set()
    for link in root.findall("link"):
        ln = link.get("name")
        if not ln:
            raise RobotError(
                "robot.urdf", described(f"{name}: a <link> without name"), "named links"
            )
        if ln in links:
            raise RobotError(
                "robot.urdf", described(f"{name}: link '{ln}' twice"), "unique link names"
            )
        links.add(ln)
        for inert in link.iter("inertial"):
            for m in inert.iter("mass"):
                v = _numbers(m.get("value"), f"{name}: link '{ln}' mass", 1)
                if v and v[0] < 0:
                    raise RobotError(f"{name}: link '{ln}' mass", v[0], "a non-negative mass")
            for i in inert.iter("inertia"):
                for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                    _numbers(i.get(k), f"{name}: link '{ln}' inertia {k}", 1)
        for o in link.iter("origin"):
            _numbers(o.get("xyz"), f"{name}: link '{ln}' origin xyz", 3)
            _numbers(o.get("rpy"), f"{name}: link '{ln}' origin rpy", 3)
        for m in link.iter("mesh"):
            fn = m.get("filename")
            if fn:
                meshes.add(resolve_resource(fn, path, package_dirs))
    _check_meshes(name, meshes)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for j in root.findall("joint"):
        jn = j.get("name", "?")
        par = j.find("parent")
        chi = j.find("child")
        p = par.get("link") if par is not None else None
        c = chi.get("link") if chi is not None else None
        if p not in links or c not in links:
            raise RobotError(
                f"{name}: joint '{jn}'",
                described(f"parent {p!r}, child {c!r}"),
                "existing parent and child links",
            )
        if c in parent_of:
            raise RobotError(
                f"{name}: link '{c}'",
                described(f"two parents ('{parent_of[c]}', '{p}')"),
                "one parent joint per link",
            )
        parent_of[c] = p
        children.setdefault(p, []).append(c)
        for o in j.iter("origin"):
            _numbers(o.get("xyz"), f"{name}: joint '{jn}' origin xyz", 3)
            _numbers(o.get("rpy"), f"{name}: joint '{jn}' origin rpy", 3)
        ax = j.find("axis")
        if ax is not None and j.get("type") in ("revolute", "continuous", "prismatic"):
            v = _numbers(ax.get("xyz"), f"{name}: joint '{jn}' axis", 3)
            if v and math.sqrt(sum(x * x for x in v)) < 1e-9:
                raise RobotError(f"{name}: joint '{jn}' axis", ax.get("xyz"), "a non-zero axis")
        lim = j.find("limit")
        if lim is not None:
            for k in ("lower", "upper", "effort", "velocity"):
                _numbers(lim.get(k), f"{name}: joint '{jn}' limit {k}", 1)
    # cycle check: walk up from every link, each link walked once (linear in the links)
    done: set[str] = set()
    for start in links:
        path_seen: set[str] = set()
        node = start
        while node not in done:
            if node in path_seen:
                raise RobotError(
                    f"{name}: joint graph",
                    described(f"a cycle through link '{node}'"),
                    "a tree of links",
                )
            path_seen.add(node)
            if node not in parent_of:
                break
            node = parent_of[node]
        done |= path_seen
    roots = [ln for ln in links if ln not in parent_of]
    if len(roots) != 1:
        raise RobotError(
            f"{name}: joint graph", described(f"{len(roots)} root links"), "exactly one root link"
        )


def _check_meshes(name: str, meshes: set[Path]) -> None:
    """Each mesh that exists is a regular file (a FIFO would block the loader, a device feed it
    forever) of at most :data:`MAX_MESH_BYTES`, and all at most :data:`MAX_MESHES_BYTES`; a
    missing one is left to the loader, which reports it."""
    total = 0
    for m in sorted(meshes):
        try:
            st = m.stat()
        except (OSError, ValueError):
            continue
        if not stat.S_ISREG(st.st_mode):
            raise RobotError(f"{name}: mesh", m.name, "a mesh file (a regular file)")
        if st.st_size > MAX_MESH_BYTES:
            raise RobotError(
                f"{name}: mesh",
                described(f"{m.name} ({st.st_size} bytes)"),
                f"at most {MAX_MESH_BYTES} bytes",
            )
        total += st.st_size
    if total > MAX_MESHES_BYTES:
        raise RobotError(
            f"{name}: meshes",
            described(f"{len(meshes)} meshes of {total} bytes"),
            f"at most {MAX_MESHES_BYTES} bytes together",
        )


__all__ = [
    "MAX_DOFS",
    "MAX_GEOMETRIES",
    "MAX_LINKS",
    "MAX_MESHES_BYTES",
    "MAX_MESH_BYTES",
    "MAX_URDF_BYTES",
    "check_urdf",
    "resolve_resource",
]
