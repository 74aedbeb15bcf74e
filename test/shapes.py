"""Synthetic test shapes (a module of its own: two conftest modules exist, and which one
`import conftest` finds depends on the order pytest loaded them)."""
import numpy as np


def grid_plate(size=0.2, spacing=0.001):
    """A flat square plate in z = 0, side ``size``, as an (N, 3) grid and +z normals."""
    ticks = np.arange(-size / 2, size / 2 + 1e-12, spacing)
    x, y = np.meshgrid(ticks, ticks)
    points = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    normals = np.tile([0.0, 0.0, 1.0], (points.shape[0], 1))
    return points, normals
