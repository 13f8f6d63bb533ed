"""What the URDF generators of this folder share: box inertia and a box link with uniform
density (collision geometry for coal)."""

from __future__ import annotations


def box_inertia(m: float, sx: float, sy: float, sz: float) -> str:
    """``<inertia>`` of a uniform box of mass ``m`` [kg] and edges ``sx, sy, sz`` [m]."""
    ixx, iyy, izz = (m / 12 * (b * b + c * c) for b, c in ((sy, sz), (sx, sz), (sx, sy)))
    return f'<inertia ixx="{ixx:.4e}" iyy="{iyy:.4e}" izz="{izz:.4e}" ixy="0" ixz="0" iyz="0"/>'


def link(name: str, size: tuple[float, float, float], center: tuple[float, float, float],
         mass: float, collision: bool = True) -> str:
    """A ``<link>``: a box of ``size`` centred at ``center`` (link frame), its inertia, and the
    box as collision geometry unless ``collision`` is false."""
    s = " ".join(f"{v:g}" for v in size)
    c = " ".join(f"{v:g}" for v in center)
    col = (
        f'<collision><origin xyz="{c}"/><geometry><box size="{s}"/></geometry></collision>'
        if collision
        else ""
    )
    return (
        f'  <link name="{name}">\n'
        f'    <inertial><origin xyz="{c}"/><mass value="{mass:g}"/>{box_inertia(mass, *size)}'
        f"</inertial>\n    {col}\n  </link>\n"
    )
