"""A stranded overhead ground wire, built procedurally as a triangle mesh.

The wire is a layer of helical outer strands (round wires laid around a core), the way a real
aluminium-clad steel ground wire is made.  Each strand is a tube of radius ``r_s`` swept along a
helix of radius ``R = D/2 - r_s``.  Normals are analytic (radial from the strand's own centre line),
so every strand catches light and shadow on its own, as the real ones do.

All lengths are metres; the wire's axis is the local x axis, centred on the origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conventions import WIRE_DIAMETER_M

__all__ = ["WireGeometry", "strand_mesh", "core_mesh"]


@dataclass(frozen=True)
class WireGeometry:
    """The construction of a stranded wire.

    diameter_m: overall diameter D (16 mm by default, as in the paper).
    n_strands: number of outer strands; the strand diameter follows from D and n so that
        neighbouring strands touch.
    lay_ratio: lay length / diameter (10 to 16 for ground wires); the lay angle is
        atan(pi * (D - d_s) / lay_length).
    handedness: +1 right-hand lay, -1 left-hand lay.
    """

    diameter_m: float = WIRE_DIAMETER_M
    n_strands: int = 14
    lay_ratio: float = 13.0
    handedness: int = 1

    def __post_init__(self) -> None:
        if not 0.004 <= self.diameter_m <= 0.05:
            raise ValueError(f"wire diameter {self.diameter_m} m is outside 4 to 50 mm")
        if not 6 <= self.n_strands <= 30:
            raise ValueError(f"n_strands {self.n_strands} is outside 6 to 30")
        if not 5.0 <= self.lay_ratio <= 25.0:
            raise ValueError(f"lay_ratio {self.lay_ratio} is outside 5 to 25")

    @property
    def strand_radius_m(self) -> float:
        """Radius of a strand such that n strands on a circle touch: r = R sin(pi / n)."""
        s = np.sin(np.pi / self.n_strands)
        return float(self.diameter_m / 2 * s / (1 + s))

    @property
    def helix_radius_m(self) -> float:
        return self.diameter_m / 2 - self.strand_radius_m

    @property
    def lay_length_m(self) -> float:
        return self.lay_ratio * self.diameter_m

    @property
    def lay_angle_deg(self) -> float:
        return float(np.degrees(np.arctan(2 * np.pi * self.helix_radius_m / self.lay_length_m)))


def strand_mesh(
    geom: WireGeometry,
    length_m: float,
    samples_per_lay: int = 40,
    ring: int = 8,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All outer strands of a wire segment of ``length_m`` as one mesh.

    Returns ``(vertices (V,3), normals (V,3), texcoords (V,2), faces (F,3) int32)``.  The texture
    coordinate u runs along the segment from 0 to 1; v runs around the strands: strand j covers
    [j / n, (j + 1) / n), starting at its outer crest and passing its contact lines with the
    neighbouring strands at a quarter and three quarters of its span.  Each ring repeats its
    first vertex at 2 pi so that the texture has no seam.
    """
    r_s = geom.strand_radius_m
    r_h = geom.helix_radius_m
    lay = geom.lay_length_m
    n_t = max(2, int(np.ceil(length_m / lay * samples_per_lay)) + 1)
    x = np.linspace(-length_m / 2, length_m / 2, n_t)
    k = geom.handedness * 2 * np.pi / lay
    psi = np.linspace(0.0, 2 * np.pi, ring + 1)
    nr = ring + 1

    verts, norms, uvs, faces = [], [], [], []
    offset = 0
    for j in range(geom.n_strands):
        phase = 2 * np.pi * j / geom.n_strands + k * x
        # Centre line c(x) = (x, r_h cos, r_h sin); tangent t = (1, -r_h k sin, r_h k cos).
        c = np.stack([x, r_h * np.cos(phase), r_h * np.sin(phase)], axis=1)
        t = np.stack([np.ones_like(x), -r_h * k * np.sin(phase), r_h * k * np.cos(phase)], axis=1)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        radial = np.stack([np.zeros_like(x), np.cos(phase), np.sin(phase)], axis=1)
        e1 = radial - np.sum(radial * t, axis=1, keepdims=True) * t
        e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
        e2 = np.cross(t, e1)
        cp, sp = np.cos(psi)[None, :, None], np.sin(psi)[None, :, None]
        n = cp * e1[:, None, :] + sp * e2[:, None, :]
        v = c[:, None, :] + r_s * n
        verts.append(v.reshape(-1, 3))
        norms.append(n.reshape(-1, 3))
        uu = np.repeat((x - x[0])[:, None] / length_m, nr, axis=1)
        vv = np.repeat((j + psi[None, :] / (2 * np.pi)) / geom.n_strands, n_t, axis=0)
        uvs.append(np.stack([uu, vv], axis=2).reshape(-1, 2))
        i0 = np.arange(n_t - 1)[:, None] * nr
        a = i0 + np.arange(ring)[None, :]
        b = a + 1
        quad_a, quad_b, quad_c, quad_d = a, b, a + nr, b + nr
        # Counter-clockwise seen from outside: (c - a) x (b - a) points along the normal.
        tri1 = np.stack([quad_a, quad_b, quad_c], axis=2)
        tri2 = np.stack([quad_b, quad_d, quad_c], axis=2)
        faces.append(np.concatenate([tri1.reshape(-1, 3), tri2.reshape(-1, 3)]) + offset)
        offset += n_t * nr
    return (
        np.concatenate(verts),
        np.concatenate(norms),
        np.concatenate(uvs),
        np.concatenate(faces).astype(np.int32),
    )


def core_mesh(radius_m: float, length_m: float, ring: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder (the dark core seen between the strands): ``(vertices, faces)``."""
    psi = np.linspace(0, 2 * np.pi, ring, endpoint=False)
    xs = np.array([-length_m / 2, length_m / 2])
    v = np.array([[xx, radius_m * np.cos(p), radius_m * np.sin(p)] for xx in xs for p in psi])
    a = np.arange(ring)
    b = (a + 1) % ring
    faces = np.concatenate([np.stack([a, b, a + ring], 1), np.stack([b, b + ring, a + ring], 1)])
    return v, faces.astype(np.int32)
