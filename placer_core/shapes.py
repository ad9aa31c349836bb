"""Rigid shapes as unions of convex parts, the common geometry of the whole project.

A :class:`Shape` is what a simulator, a collision checker and a point-cloud sampler all need
to agree on: a list of convex :class:`Part` s, each a primitive (box, cylinder, sphere,
capsule) or a convex polytope, placed in the shape's own frame.  Concave things (a mug's
cavity, a rack's slots, a hook) are unions of convex parts, which is also how pybullet and
fcl collide them fastest.  This module knows no simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal, TypeVar, cast

import numpy as np
import trimesh

from placer_core.geometry import FloatArray, check_transform, transform_from, transform_points

_T = TypeVar("_T")
PartKind = Literal["box", "cylinder", "sphere", "capsule", "convex"]
_SECTIONS = 24  # facets of a cylinder when turned into a mesh


@dataclass(frozen=True)
class Part:
    """One convex piece of a shape.

    Attributes:
        kind: primitive type.
        size: box: full side lengths (x, y, z); cylinder and capsule: (radius, length) along
            the part's Z (capsule length excludes the caps); sphere: (radius,); convex: ().
        shape2part: (4, 4) pose of the part frame in the shape frame.
        vertices: convex only: (V, 3) vertices in the part frame.
        rgba: colour, components in [0, 1].
    """

    kind: PartKind
    size: tuple[float, ...]
    shape2part: FloatArray = field(default_factory=lambda: np.eye(4))
    vertices: FloatArray | None = None
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)

    def __post_init__(self) -> None:
        check_transform(self.shape2part, f"{self.kind} part pose")
        need = {"box": 3, "cylinder": 2, "capsule": 2, "sphere": 1, "convex": 0}[self.kind]
        if len(self.size) != need or any((not np.isfinite(s)) or s <= 0 for s in self.size):
            raise ValueError(f"{self.kind} part: expected {need} positive sizes, got {self.size}")
        if self.kind == "convex" and (self.vertices is None or len(self.vertices) < 4):
            raise ValueError("convex part: needs at least 4 vertices")

    def __getstate__(self) -> dict[str, object]:
        # the cached meshes are rebuilt on demand; pickles (executor jobs) stay small
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_cache")}

    def local_mesh(self) -> trimesh.Trimesh:
        """Triangle mesh of the part in its own frame (a fresh copy: callers may transform it)."""
        # built once per part: a convex part's hull (qhull and normal repair) took 3.5 ms and
        # contains()/mesh() run thousands of times per robot trial (measured: 24 s of a 54 s
        # trial); a copy of the cached mesh is 0.15 ms and the same mesh
        cached = self.__dict__.get("_cache_mesh")
        if cached is None:
            cached = self._build_mesh()
            object.__setattr__(self, "_cache_mesh", cached)
        return cached.copy()

    def _build_mesh(self) -> trimesh.Trimesh:
        if self.kind == "box":
            return trimesh.creation.box(extents=self.size)
        if self.kind == "cylinder":
            return trimesh.creation.cylinder(radius=self.size[0], height=self.size[1], sections=_SECTIONS)
        if self.kind == "capsule":
            return trimesh.creation.capsule(radius=self.size[0], height=self.size[1], count=[12, 12])
        if self.kind == "sphere":
            return trimesh.creation.icosphere(subdivisions=2, radius=self.size[0])
        assert self.vertices is not None
        return trimesh.convex.convex_hull(np.asarray(self.vertices))

    def mesh(self) -> trimesh.Trimesh:
        """Triangle mesh of the part in the shape frame."""
        m = self.local_mesh()
        m.apply_transform(self.shape2part)
        return m

    def memo(self, key: str, make: Callable[[Part], _T]) -> _T:
        """``make(self)``, computed once per ``key`` and kept with this (immutable) part.

        For what other modules derive from a part (fcl geometries, made per collision checker
        and per base pose the navigation tries): it lives as long as the part and, like the
        cached meshes, stays out of pickles.
        """
        memo = self.__dict__.get("_cache_memo")
        if memo is None:
            memo = {}
            object.__setattr__(self, "_cache_memo", memo)
        if key not in memo:
            memo[key] = make(self)
        return cast("_T", memo[key])

    def local_arrays(self) -> tuple[FloatArray, np.ndarray]:
        """(V, 3) vertices and (F, 3) int64 faces of :meth:`local_mesh`, part frame (read-only, made once)."""
        cached = self.__dict__.get("_cache_arrays")
        if cached is None:
            m = self.local_mesh()
            V = np.array(m.vertices, dtype=np.float64)
            F = np.array(m.faces, dtype=np.int64)
            V.flags.writeable = F.flags.writeable = False
            cached = (V, F)
            object.__setattr__(self, "_cache_arrays", cached)
        return cached

    def shape_vertices(self) -> FloatArray:
        """(V, 3) vertices of :meth:`mesh`, shape frame (read-only, made once).

        Why: collision checkers are built per base pose the navigation tries, each taking
        every obstacle part's box from its vertices; a mesh copy per part was a fifth of apt-1's
        goal choice (py-spy at 15efdba).
        """
        cached = self.__dict__.get("_cache_shape_vertices")
        if cached is None:
            V, _ = self.local_arrays()
            cached = transform_points(self.shape2part, V)
            cached.flags.writeable = False
            object.__setattr__(self, "_cache_shape_vertices", cached)
        return cached

    def contains(self, points_shape: FloatArray, margin: float = 1e-4) -> np.ndarray:
        """Boolean mask of points (N, 3, shape frame) strictly inside the part by ``margin``."""
        P = transform_points(np.linalg.inv(self.shape2part), points_shape)
        if self.kind == "box":
            h = np.asarray(self.size) / 2 - margin
            return np.all(np.abs(P) < h, axis=1)
        if self.kind == "sphere":
            return np.linalg.norm(P, axis=1) < self.size[0] - margin
        if self.kind == "cylinder":
            r, L = self.size
            return (np.hypot(P[:, 0], P[:, 1]) < r - margin) & (np.abs(P[:, 2]) < L / 2 - margin)
        if self.kind == "capsule":
            r, L = self.size
            z = np.clip(P[:, 2], -L / 2, L / 2)
            return np.linalg.norm(P - np.stack([0 * z, 0 * z, z], 1), axis=1) < r - margin
        eq = self.__dict__.get("_cache_planes")
        if eq is None:
            eq = _hull_planes(self.local_mesh())
            object.__setattr__(self, "_cache_planes", eq)
        return np.all(P @ eq[:, :3].T + eq[:, 3] < -margin, axis=1)


def _hull_planes(hull: trimesh.Trimesh) -> FloatArray:
    n = np.asarray(hull.face_normals)
    d = -np.einsum("ij,ij->i", n, np.asarray(hull.triangles_center))
    return np.column_stack([n, d])


@dataclass(frozen=True)
class Shape:
    """A rigid union of convex parts, in its own (canonical) frame."""

    parts: tuple[Part, ...]

    def __post_init__(self) -> None:
        if not self.parts:
            raise ValueError("shape: needs at least one part")

    def mesh(self) -> trimesh.Trimesh:
        """All parts as one (possibly self-intersecting) triangle mesh, shape frame."""
        out = trimesh.util.concatenate([p.mesh() for p in self.parts])
        assert isinstance(out, trimesh.Trimesh)  # concatenating meshes gives a mesh
        return out

    def bounds(self) -> FloatArray:
        """Axis-aligned bounds (2, 3) in the shape frame: [min, max]."""
        return np.asarray(self.mesh().bounds, dtype=np.float64)

    def extents(self) -> FloatArray:
        """Side lengths (3,) of the axis-aligned bounding box in the shape frame."""
        b = self.bounds()
        return b[1] - b[0]

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[FloatArray, FloatArray]:
        """Sample about ``n`` points on the outer surface of the union.

        Points of one part that fall inside another part are dropped, so a mug's handle
        does not leave points buried in its wall.

        Returns:
            points (M, 3) in the shape frame and their colours (M, 3) in [0, 1], M <= n.
        """
        meshes = [p.mesh() for p in self.parts]
        areas = np.array([m.area for m in meshes])
        counts = rng.multinomial(n, areas / areas.sum())
        pts, cols = [], []
        for i, (m, c) in enumerate(zip(meshes, counts, strict=True)):
            if c == 0:
                continue
            P = _sample_mesh(m, int(c), rng)
            keep = np.ones(len(P), dtype=bool)
            for j, other in enumerate(self.parts):
                if j != i:
                    keep &= ~other.contains(P)
            pts.append(P[keep])
            cols.append(np.tile(self.parts[i].rgba[:3], (int(keep.sum()), 1)))
        return np.concatenate(pts), np.concatenate(cols)

    def transformed(self, A2shape: FloatArray) -> Shape:
        """The same shape with every part moved by ``A2shape`` (new frame A)."""
        T = check_transform(A2shape)
        return Shape(tuple(Part(p.kind, p.size, T @ p.shape2part, p.vertices, p.rgba) for p in self.parts))


def _sample_mesh(m: trimesh.Trimesh, count: int, rng: np.random.Generator) -> FloatArray:
    # trimesh's sampler uses a global RNG; sample barycentrically ourselves to stay seeded.
    tri = np.asarray(m.triangles)
    a = np.asarray(m.area_faces)
    idx = rng.choice(len(tri), size=count, p=a / a.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    t = tri[idx]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


# Constructors used by the model library -----------------------------------------------------


def box(size: tuple[float, float, float], at: tuple[float, float, float] = (0, 0, 0),
        R: FloatArray | None = None, rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)) -> Part:
    """A box of full side lengths ``size`` centred at ``at`` (rotated by ``R``)."""
    return Part("box", tuple(float(s) for s in size), transform_from(np.eye(3) if R is None else R, at), None, rgba)


def cylinder(radius: float, length: float, at: tuple[float, float, float] = (0, 0, 0),
             R: FloatArray | None = None, rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)) -> Part:
    """A cylinder along its local Z, centred at ``at`` (rotated by ``R``)."""
    pose = transform_from(np.eye(3) if R is None else R, at)
    return Part("cylinder", (float(radius), float(length)), pose, None, rgba)


def sphere(radius: float, at: tuple[float, float, float] = (0, 0, 0),
           rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)) -> Part:
    """A sphere centred at ``at``."""
    return Part("sphere", (float(radius),), transform_from(np.eye(3), at), None, rgba)


def capsule(radius: float, length: float, at: tuple[float, float, float] = (0, 0, 0),
            R: FloatArray | None = None, rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)) -> Part:
    """A capsule along its local Z (``length`` between cap centres)."""
    pose = transform_from(np.eye(3) if R is None else R, at)
    return Part("capsule", (float(radius), float(length)), pose, None, rgba)


def convex(vertices: FloatArray, rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)) -> Part:
    """A convex polytope, the hull of ``vertices`` (V, 3) given in the shape frame."""
    return Part("convex", (), np.eye(4), np.asarray(vertices, dtype=np.float64), rgba)
