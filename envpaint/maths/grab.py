"""The rotate tool's grab: carry the light seen at one surface point to another.

Section 4.3 of the paper asks only that the colour under the cursor stay the colour that was
grabbed. Three equations in three angles have many solutions, and the nearest one to the
start often brightens the whole model or rolls the environment about the view axis. An
artist who grabs a highlight means "move the light that makes it", so envpaint rotates the
environment by the smallest rotation that takes the grabbed point's *grab direction* to the
cursor point's: the mirror direction where the colour is mostly reflection, the normal where
it is mostly diffuse, and their blend in between,

    g(x) = normalise(s r(x) + (1 - s) n(x)),   r = 2 (n . v) n - v,

with s the specular share of the grabbed colour, the same s at both ends. The rotation is
about g0 x g1, so there is no roll the drag did not ask for, and a small drag is a small
rotation. For a mirror the highlight lands exactly under the cursor.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from envpaint.maths.rotation import euler_matrix

F64 = NDArray[np.float64]


def _unit(v: F64) -> F64:
    v = np.asarray(v, dtype=np.float64)
    norm = float(np.linalg.norm(v))
    if not np.isfinite(norm) or norm == 0:
        raise ValueError(f"a direction must be finite and non-zero, got {v.tolist()}")
    return v / norm


def minimal_rotation(a: F64, b: F64) -> F64:
    """The (3, 3) rotation taking direction a to direction b about the axis a x b."""
    a, b = _unit(a), _unit(b)
    axis = np.cross(a, b)
    sin, cos = float(np.linalg.norm(axis)), float(np.clip(a @ b, -1.0, 1.0))
    if sin < 1e-12:
        if cos > 0:
            return np.eye(3)
        # opposite: half a turn about any axis perpendicular to a
        other = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = np.cross(a, other)
        return Rotation.from_rotvec(np.pi * _unit(axis)).as_matrix()
    return Rotation.from_rotvec(axis / sin * np.arctan2(sin, cos)).as_matrix()


def euler_angles(matrix: F64) -> F64:
    """J = (alpha, beta, gamma) with euler_matrix(J) = matrix (the inverse of euler_matrix)."""
    return np.asarray(Rotation.from_matrix(np.asarray(matrix, np.float64)).as_euler("xyz"))


def grab_direction(point: F64, normal: F64, eye: F64, specular_share: float) -> F64:
    """g(x): the blend of the mirror direction and the normal by the specular share."""
    n, v = _unit(normal), _unit(np.asarray(eye, np.float64) - np.asarray(point, np.float64))
    mirror = 2.0 * float(n @ v) * n - v
    s = float(np.clip(specular_share, 0.0, 1.0))
    blend = s * mirror + (1.0 - s) * n
    return _unit(blend) if np.linalg.norm(blend) > 1e-9 else n


def grab_rotation(angles: F64, start: F64, end: F64) -> F64:
    """Euler angles of the environment after carrying direction ``start`` to ``end``:
    the minimal rotation composed after the current one (the light moves with it)."""
    return euler_angles(minimal_rotation(start, end) @ euler_matrix(angles))
