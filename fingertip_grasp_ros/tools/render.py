"""Pictures for people: PNG files drawn headless with matplotlib (Agg)."""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.cloud import PointCloud
from fingertip_grasp_ros.core.hierarchy import FingertipHierarchy


def _axes_equal(ax, points: np.ndarray) -> None:
    centre = 0.5 * (points.max(axis=0) + points.min(axis=0))
    half = 0.5 * float(np.max(points.max(axis=0) - points.min(axis=0)))
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)


def render_fingertip_space(cloud: PointCloud, hierarchy: FingertipHierarchy, path: str,
                           title: str = '') -> None:
    """Write a PNG: the cloud in grey, each fingertip unit as a dot coloured by its cell at the
    search's top level, with a short normal; two views side by side."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    space = hierarchy.space
    top = hierarchy.search_top_level
    labels = hierarchy.labels[top] if len(space) else np.zeros(0, int)
    colours = plt.get_cmap('tab20')(labels % 20) if len(space) else None
    rng = np.random.default_rng(0)
    shown = cloud.points[rng.choice(len(cloud), size=min(len(cloud), 6000), replace=False)]
    figure = plt.figure(figsize=(12, 6), dpi=100)
    for k, (elevation, azimuth) in enumerate([(20, -60), (20, 120)]):
        ax = figure.add_subplot(1, 2, k + 1, projection='3d')
        ax.scatter(*shown.T, s=0.5, c='0.75', depthshade=False)
        if len(space):
            ax.scatter(*space.positions.T, s=9, c=colours, depthshade=False)
            tips = space.positions + 0.5 * space.radius * space.normals
            for start, end, colour in zip(space.positions, tips, colours):
                ax.plot(*np.stack([start, end]).T, color=colour, linewidth=0.6)
        ax.view_init(elev=elevation, azim=azimuth)
        _axes_equal(ax, cloud.points)
        ax.set_xlabel('x [m]')
        ax.set_ylabel('y [m]')
        ax.set_zlabel('z [m]')
    counts = hierarchy.cell_counts if len(space) else [0]
    figure.suptitle(f'{title}\n{len(space)} fingertip units (r = {space.radius * 1000:.1f} mm), '
                    f'cells per level {counts}, colour = cell at level {top}')
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
