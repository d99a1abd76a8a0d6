"""The 18 objects of the simulated bag-of-words dataset: heightfield plates as triangle meshes.

Each object is a fixed, flat, low solid: a thin base slab (top at z = 0, 2 mm thick, so every
press finds a surface) carrying a raised relief ``z = h(x, y)`` of up to ~8 mm, designed so the
tactile pad pressed from above sees distinct features: straight edges, convex and concave
corners, bumps, ridges, holes and curved parts. A height map on a regular grid (``GRID_M``)
becomes one closed triangle mesh (top surface, four walls, bottom), written as an OBJ file in
``sim/objects/bow_meshes/`` and named by an ordinary object file ``sim/objects/bow_*.yaml``
(``shape: {type: mesh, file: bow_meshes/..., concave: true}``, exact triangles: PyBullet's
ray test is exact against them, see :mod:`sim.objects`).

Regenerate after editing a design (the OBJ files are committed)::

    python -m sim.bow_objects

The height functions are numpy only and deterministic; :func:`heightmap` is also what the
dataset collector uses to pick press positions on the relief (:mod:`explore.recognize.dataset`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["BOW_OBJECTS", "GRID_M", "BASE_THICKNESS_M", "BowDesign", "heightmap", "mesh_text", "write_all"]

GRID_M = 0.0015  # height-map spacing: 1.5 mm, under half the 3.4 mm taxel pitch
BASE_THICKNESS_M = 0.002  # slab under the relief, top at z = 0
RELIEF_M = 0.006  # default relief height above the slab
_DIR = Path(__file__).resolve().parent / "objects"

HeightFn = Callable[[NDArray, NDArray], NDArray]


@dataclass(frozen=True)
class BowDesign:
    """One object: its extent (x, y half-sizes, m), relief height function, and description."""

    name: str
    half_extent_m: tuple[float, float]
    height: HeightFn
    description: str
    color: tuple[float, float, float, float] = (0.6, 0.6, 0.65, 1.0)


# --- building blocks (metres; each returns a height map, 0 where absent) -----------------------

def _box(x: NDArray, y: NDArray, cx: float, cy: float, hx: float, hy: float, h: float = RELIEF_M,
         yaw_deg: float = 0.0) -> NDArray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    u = c * (x - cx) + s * (y - cy)
    v = -s * (x - cx) + c * (y - cy)
    return np.where((np.abs(u) <= hx) & (np.abs(v) <= hy), h, 0.0)


def _disc(x: NDArray, y: NDArray, cx: float, cy: float, r: float, h: float = RELIEF_M) -> NDArray:
    return np.where((x - cx) ** 2 + (y - cy) ** 2 <= r * r, h, 0.0)


def _cap(x: NDArray, y: NDArray, cx: float, cy: float, r_base: float, h: float) -> NDArray:
    """A spherical cap of base radius ``r_base`` and height ``h``."""
    R = (r_base ** 2 + h ** 2) / (2.0 * h)
    d2 = (x - cx) ** 2 + (y - cy) ** 2
    z = np.sqrt(np.maximum(R * R - d2, 0.0)) - (R - h)
    return np.where(d2 <= r_base * r_base, np.maximum(z, 0.0), 0.0)


def _polygon(x: NDArray, y: NDArray, verts: list[tuple[float, float]], h: float = RELIEF_M) -> NDArray:
    """Even-odd fill of a polygon."""
    inside = np.zeros(x.shape, dtype=bool)
    n = len(verts)
    for i in range(n):
        x1, y1 = verts[i]
        x2, y2 = verts[(i + 1) % n]
        cond = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = (x2 - x1) * (y - y1) / (y2 - y1) + x1
        inside ^= cond & (x < xi)
    return np.where(inside, h, 0.0)


def _union(*maps: NDArray) -> NDArray:
    return np.maximum.reduce(maps)


def _mm(v: float) -> float:
    return v / 1000.0


# --- the 18 designs -----------------------------------------------------------------------------

def _bar(x, y):
    return _box(x, y, 0, 0, _mm(55), _mm(7))


def _cross(x, y):
    return _union(_box(x, y, 0, 0, _mm(45), _mm(8)), _box(x, y, 0, 0, _mm(8), _mm(45)))


def _ring(x, y):
    r2 = x * x + y * y
    return np.where((r2 <= _mm(33) ** 2) & (r2 >= _mm(27) ** 2), RELIEF_M, 0.0)


def _disc_obj(x, y):
    return _union(*[_disc(x, y, _mm(26) * math.cos(a), _mm(26) * math.sin(a), _mm(10))
                    for a in np.arange(3) * 2 * math.pi / 3])


def _square_hole(x, y):
    outer = _box(x, y, 0, 0, _mm(40), _mm(40))
    return np.where(_disc(x, y, 0, 0, _mm(20)) > 0, 0.0, outer)


def _dots(x, y):
    out = np.zeros_like(x)
    for i in range(-3, 4):
        for j in range(-3, 4):
            out = np.maximum(out, _cap(x, y, _mm(11) * i, _mm(11) * j, _mm(3.5), _mm(3.5)))
    return out


def _ridges(x, y):
    plate = _box(x, y, 0, 0, _mm(45), _mm(40), _mm(2))
    ridge = np.where(np.abs(((x + _mm(45)) % _mm(12)) - _mm(6)) <= _mm(2), _mm(6), 0.0)
    return np.where(plate > 0, np.maximum(plate, ridge), 0.0)


def _dome(x, y):
    return _cap(x, y, 0, 0, _mm(40), _mm(8))


def _triangle(x, y):
    return _polygon(x, y, [(_mm(-30), _mm(-26)), (_mm(30), _mm(-26)), (_mm(0), _mm(26))])


def _l_bracket(x, y):
    return _union(_box(x, y, _mm(-10), _mm(-30), _mm(40), _mm(9)), _box(x, y, _mm(-41), _mm(5), _mm(9), _mm(40)))


def _comb(x, y):
    spine = _box(x, y, 0, _mm(-30), _mm(50), _mm(7))
    teeth = _union(*[_box(x, y, _mm(-45 + 9 * i), _mm(2), _mm(2.2), _mm(26)) for i in range(11)])
    return _union(spine, teeth)


def _wave(x, y):
    plate = _box(x, y, 0, 0, _mm(45), _mm(40), 1.0)
    z = _mm(4) + _mm(3) * np.sin(2 * math.pi * x / _mm(30)) * np.cos(2 * math.pi * y / _mm(30))
    return np.where(plate > 0, z, 0.0)


def _holes(x, y):
    plate = _box(x, y, 0, 0, _mm(42), _mm(42))
    holes = np.zeros_like(x, dtype=bool)
    for i in (-2, -1, 0, 1, 2):
        for j in (-2, -1, 0, 1, 2):
            holes |= (x - _mm(16) * i) ** 2 + (y - _mm(16) * j) ** 2 <= _mm(5) ** 2
    return np.where(holes, 0.0, plate)


def _wedge(x, y):
    plate = _box(x, y, 0, 0, _mm(45), _mm(35), 1.0)
    z = _mm(1) + _mm(7) * (x + _mm(45)) / _mm(90)
    return np.where(plate > 0, z, 0.0)


def _letter_e(x, y):
    letter = _union(
        _box(x, y, _mm(-16), 0, _mm(5), _mm(26)),
        _box(x, y, _mm(2), _mm(21), _mm(18), _mm(5)),
        _box(x, y, _mm(0), _mm(0), _mm(15), _mm(4)),
        _box(x, y, _mm(2), _mm(-21), _mm(18), _mm(5)),
    )
    dome = _cap(x, y, 0, 0, _mm(45), _mm(12))
    return np.where(dome > 0, dome + np.where(letter > 0, _mm(3), 0.0), 0.0)


def _wrench(x, y):
    handle = _box(x, y, _mm(-15), 0, _mm(42), _mm(8))
    head = _disc(x, y, _mm(38), 0, _mm(18))
    jaw = _box(x, y, _mm(48), 0, _mm(14), _mm(8))
    return np.where(jaw > 0, 0.0, _union(handle, head))


def _star(x, y):
    verts = []
    for i in range(10):
        r = _mm(45) if i % 2 == 0 else _mm(19)
        a = math.pi / 2 + i * math.pi / 5
        verts.append((r * math.cos(a), r * math.sin(a)))
    return _polygon(x, y, verts)


def _half_cylinder(x, y):
    r = _mm(9)
    z = np.sqrt(np.maximum(r * r - y * y, 0.0)) - _mm(2)
    return np.where((np.abs(x) <= _mm(50)) & (np.abs(y) < r), np.maximum(z, 0.0), 0.0)


def _steps(x, y):
    plate = _box(x, y, 0, 0, _mm(45), _mm(35), 1.0)
    z = _mm(2) + _mm(2) * np.clip(np.floor((x + _mm(45)) / _mm(18)), 0, 4)
    return np.where(plate > 0, z, 0.0)


_GREY = (0.62, 0.62, 0.66, 1.0)
BOW_OBJECTS: tuple[BowDesign, ...] = (
    BowDesign("bow_bar", (0.065, 0.03), _bar, "a straight bar 110 x 14 mm: two long parallel edges, square ends"),
    BowDesign("bow_cross", (0.055, 0.055), _cross, "a plus sign of 16 mm arms: convex and concave right-angle corners"),
    BowDesign("bow_ring", (0.05, 0.05), _ring, "a thin ring, radii 27-33 mm: a narrow curved ridge"),
    BowDesign("bow_disc", (0.05, 0.05), _disc_obj, "three discs of radius 10 mm: tight convex arcs"),
    BowDesign("bow_square_hole", (0.05, 0.05), _square_hole, "an 80 mm square plate with a 40 mm round hole: a concave arc and outer corners"),
    BowDesign("bow_dots", (0.045, 0.045), _dots, "a 7 x 7 array of 7 mm hemispherical bumps at 11 mm on a flatbed"),
    BowDesign("bow_ridges", (0.055, 0.05), _ridges, "a 2 mm plate with 4 mm wide, 6 mm tall parallel ridges at 12 mm"),
    BowDesign("bow_dome", (0.05, 0.05), _dome, "a spherical cap, 80 mm across and 8 mm high: a smooth curved surface"),
    BowDesign("bow_triangle", (0.04, 0.035), _triangle, "a 60 mm triangle plate: three sharp convex corners"),
    BowDesign("bow_l_bracket", (0.06, 0.055), _l_bracket, "an L of 18 mm wide arms: one concave and five convex corners"),
    BowDesign("bow_comb", (0.06, 0.045), _comb, "a comb: a 14 mm spine with eleven 4.4 mm teeth at 9 mm"),
    BowDesign("bow_wave", (0.055, 0.05), _wave, "an egg-crate surface: 3 mm sinusoidal bumps and dips, 30 mm period"),
    BowDesign("bow_holes", (0.05, 0.05), _holes, "an 84 mm plate with a 5 x 5 grid of 10 mm round holes"),
    BowDesign("bow_wedge", (0.055, 0.045), _wedge, "a ramp rising 1 to 8 mm over 90 mm: a slanted plane"),
    BowDesign("bow_letter_e", (0.05, 0.05), _letter_e, "a letter E of 8-10 mm strokes raised 3 mm on a 12 mm high dome (the paper's character E on a hemisphere)"),
    BowDesign("bow_wrench", (0.07, 0.03), _wrench, "an open-end wrench: a handle, a round head and a 16 mm jaw gap"),
    BowDesign("bow_star", (0.05, 0.05), _star, "a five-pointed star: sharp convex tips and concave notches"),
    BowDesign("bow_half_cylinder", (0.06, 0.02), _half_cylinder, "a half-round rod of radius 9 mm, 100 mm long: a curved ridge"),
)
# a staircase design kept for experiments; not one of the 18
EXTRA_OBJECTS: tuple[BowDesign, ...] = (
    BowDesign("bow_steps", (0.055, 0.045), _steps, "five 2 mm steps"),
)


def heightmap(design: BowDesign, grid_m: float = GRID_M) -> tuple[NDArray, NDArray, NDArray]:
    """(x (nx,), y (ny,), z (ny, nx)) of the top surface, z = 0 where there is only the slab."""
    hx, hy = design.half_extent_m
    nx, ny = int(round(2 * hx / grid_m)) + 1, int(round(2 * hy / grid_m)) + 1
    xs = np.linspace(-hx, hx, nx)
    ys = np.linspace(-hy, hy, ny)
    X, Y = np.meshgrid(xs, ys)
    Z = np.asarray(design.height(X, Y), dtype=float)
    Z[0, :] = Z[-1, :] = Z[:, 0] = Z[:, -1] = 0.0  # relief inside the slab
    return xs, ys, Z


def _n(v_m: float) -> str:
    """A coordinate in millimetres, short (the OBJ files are committed)."""
    return f"{v_m * 1000.0:.2f}".rstrip("0").rstrip(".") if v_m else "0"


def mesh_text(design: BowDesign, grid_m: float = GRID_M) -> str:
    """A closed OBJ mesh of the slab + relief (counter-clockwise faces seen from outside)."""
    xs, ys, Z = heightmap(design, grid_m)
    ny, nx = Z.shape
    zb = -BASE_THICKNESS_M
    lines = [f"# {design.name}: {design.description}",
             "# generated by python -m sim.bow_objects; millimetres (the object file scales by 0.001)"]
    for j in range(ny):
        for i in range(nx):
            lines.append(f"v {_n(xs[i])} {_n(ys[j])} {_n(Z[j, i])}")
    corners = [(xs[0], ys[0]), (xs[-1], ys[0]), (xs[-1], ys[-1]), (xs[0], ys[-1])]
    base = nx * ny
    for cx, cy in corners:
        lines.append(f"v {_n(cx)} {_n(cy)} {_n(zb)}")

    def vid(i: int, j: int) -> int:
        return j * nx + i + 1

    for j in range(ny - 1):
        for i in range(nx - 1):
            a, b, c, d = vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)
            lines.append(f"f {a} {b} {c}")
            lines.append(f"f {a} {c} {d}")
    b0, b1, b2, b3 = (base + k + 1 for k in range(4))
    lines.append(f"f {b0} {b2} {b1}")
    lines.append(f"f {b0} {b3} {b2}")
    # walls: the top's border vertices (all at z = 0) fanned to the two bottom corners of a side
    sides = [
        ([vid(i, 0) for i in range(nx)], b0, b1),  # y = min, x increasing
        ([vid(nx - 1, j) for j in range(ny)], b1, b2),  # x = max, y increasing
        ([vid(i, ny - 1) for i in range(nx - 1, -1, -1)], b2, b3),  # y = max, x decreasing
        ([vid(0, j) for j in range(ny - 1, -1, -1)], b3, b0),  # x = min, y decreasing
    ]
    for top, lo0, lo1 in sides:
        lines.append(f"f {lo0} {lo1} {top[-1]}")
        for k in range(len(top) - 1):
            lines.append(f"f {lo0} {top[k + 1]} {top[k]}")
    return "\n".join(lines) + "\n"


def object_yaml(design: BowDesign) -> str:
    r, g, b, a = design.color
    return (
        "kind: object\n"
        f"name: {design.name}\n"
        "description: >\n"
        f"  Bag-of-words dataset object (sim/bow_objects.py): {design.description}. A 2 mm slab with\n"
        "  a relief up to ~8 mm, pressed from above by the pad (explore dataset collect).\n"
        "shape:\n"
        "  type: mesh\n"
        f"  file: bow_meshes/{design.name}.obj\n"
        "  scale: 0.001                 # the mesh is in millimetres\n"
        "  concave: true                # exact triangles (fixed body): exact tactile rays\n"
        "mass_kg: 0.0\n"
        "friction: 0.5\n"
        f"color: [{r}, {g}, {b}, {a}]\n"
    )


def write_all(directory: Path = _DIR) -> list[Path]:
    """Write every design's OBJ (``bow_meshes/``) and object YAML into ``directory``."""
    out = []
    mesh_dir = directory / "bow_meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    for d in BOW_OBJECTS:
        (mesh_dir / f"{d.name}.obj").write_text(mesh_text(d))
        path = directory / f"{d.name}.yaml"
        path.write_text(object_yaml(d))
        out.append(path)
    return out


def design(name: str) -> BowDesign:
    for d in BOW_OBJECTS + EXTRA_OBJECTS:
        if d.name == name:
            return d
    raise KeyError(name)


if __name__ == "__main__":  # pragma: no cover
    for path in write_all():
        print(path)
