"""hull_mass of a flat cloud (one view of a plate): next to nothing, not a qhull error."""
import numpy as np

from fingertip_grasp_ros.core.grasp.disturbance import hull_mass


def test_a_flat_cloud_has_next_to_no_mass():
    grid = np.stack(np.meshgrid(np.linspace(-0.05, 0.05, 20), np.linspace(-0.05, 0.05, 20)),
                    axis=-1).reshape(-1, 2)
    plate = np.column_stack([grid, np.full(len(grid), 0.5)])
    assert 0 <= hull_mass(plate) < 1e-3
    cube = np.array([[x, y, z] for x in (0, 0.1) for y in (0, 0.1) for z in (0, 0.1)])
    assert abs(hull_mass(cube, density=1000.0) - 1.0) < 1e-9  # 1 litre of water
