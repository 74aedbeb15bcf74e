import numpy as np
from scipy.spatial.transform import Rotation

from fingertip_grasp_ros.core.realize import _rotvec_matrix


def test_rotation_vector_matrix_matches_scipy(rng):
    """The descent's own Rodrigues formula, against scipy, near zero too."""
    for rotvec in list(rng.normal(0, 1.5, (10, 3))) + [np.zeros(3), np.array([1e-14, 0, 0])]:
        assert np.allclose(_rotvec_matrix(rotvec), Rotation.from_rotvec(rotvec).as_matrix(),
                           atol=1e-12)
