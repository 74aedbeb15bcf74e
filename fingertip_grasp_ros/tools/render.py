"""Pictures for people: PNG files drawn headless with matplotlib (Agg)."""
from __future__ import annotations

import numpy as np

from fingertip_grasp_ros.core.geometry.cloud import PointCloud
from fingertip_grasp_ros.core.space.hierarchy import FingertipHierarchy
from fingertip_grasp_ros.core.geometry.rigid import perpendicular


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


def _look_at_views(contacts: np.ndarray, quat_xyzw, up=(0.0, 0.0, 1.0)) -> tuple:
    """Two camera directions that show the contacts: from the side of the hand's approach axis,
    90 degrees apart, a little from beyond the fingertips so the palm does not hide them (and,
    on a table, from above it)."""
    from scipy.spatial.transform import Rotation
    up = np.asarray(up, dtype=float)
    approach = Rotation.from_quat(quat_xyzw).as_matrix()[:, 2]
    helper = up if abs(approach @ up) < 0.9 else perpendicular(up)
    side = np.cross(approach, helper)
    side /= np.linalg.norm(side)
    other = np.cross(approach, side)
    views = [d + 0.5 * approach for d in (side, other)]
    views = [v if v @ up >= 0 else v - 2 * (v @ up) * up for v in views]  # never from below
    return contacts.mean(axis=0), [v / np.linalg.norm(v) for v in views]


def render_grasp(mesh, grasp, path: str, title: str = '', size=(480, 400),
                 urdf_path: str | None = None, support=None) -> None:
    """Write a PNG of the hand at ``grasp`` on ``mesh`` (object frame), drawn headless with
    pybullet's TinyRenderer from two views; realised contacts in red. ``support``, a table's
    ``(normal, offset)`` (``normal . x + offset = 0``, normal up), draws the table and keeps it
    down in the picture.

    Parameters
    ----------
    mesh : TriangleMesh
        The object (or its reconstructed surface), in the grasp's frame.
    grasp : Grasp
    path : str
    title : str
    size : (width, height)
        Pixels of each view.
    """
    from fingertip_grasp_ros.core.hand.bullet import pybullet
    from PIL import Image, ImageDraw

    from fingertip_grasp_ros.core.hand.pybullet_hand import BarrettHand

    with BarrettHand(urdf_path) as hand:
        client = hand.client
        hand.set_joint_positions(grasp.joint_positions)
        hand.set_pose(grasp.position, grasp.quat_xyzw)
        visual = pybullet.createVisualShape(
            pybullet.GEOM_MESH, vertices=mesh.vertices.tolist(),
            indices=mesh.triangles.reshape(-1).tolist(), rgbaColor=[0.85, 0.7, 0.45, 1.0],
            physicsClientId=client)
        pybullet.createMultiBody(0, -1, visual, physicsClientId=client)
        marker = pybullet.createVisualShape(pybullet.GEOM_SPHERE, radius=0.005,
                                            rgbaColor=[0.9, 0.1, 0.1, 1.0],
                                            physicsClientId=client)
        for contact in grasp.contacts:
            pybullet.createMultiBody(0, -1, marker, basePosition=contact.tolist(),
                                     physicsClientId=client)
        up = np.array([0.0, 0.0, 1.0])
        if support is not None:
            up = np.asarray(support[0], dtype=float) / np.linalg.norm(support[0])
            _draw_table(client, up, float(support[1]), grasp.contacts.mean(axis=0))
        centre, directions = _look_at_views(grasp.contacts, grasp.quat_xyzw, up)
        extent = float(np.max(mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0)))
        distance = 1.6 * max(extent, 0.25)
        width, height = size
        views = []
        for direction in directions:
            camera_up = up if abs(direction @ up) < 0.95 else perpendicular(up)
            view = pybullet.computeViewMatrix((centre + distance * direction).tolist(),
                                              centre.tolist(), camera_up.tolist(),
                                              physicsClientId=client)
            projection = pybullet.computeProjectionMatrixFOV(45, width / height, 0.01, 10,
                                                             physicsClientId=client)
            _, _, rgba, _, _ = pybullet.getCameraImage(
                width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER,
                lightDirection=(centre + distance * direction).tolist(),
                physicsClientId=client)
            views.append(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3])
    picture = Image.fromarray(np.concatenate(views, axis=1))
    if title:
        banner = Image.new('RGB', (picture.width, 24), (255, 255, 255))
        ImageDraw.Draw(banner).text((6, 5), title, fill=(0, 0, 0))
        stacked = Image.new('RGB', (picture.width, picture.height + 24))
        stacked.paste(banner, (0, 0))
        stacked.paste(picture, (0, 24))
        picture = stacked
    picture.save(path)


def _draw_table(client: int, up: np.ndarray, offset: float, near: np.ndarray) -> None:
    """A grey 60 cm slab whose top is the plane ``up . x + offset = 0``, under ``near``."""
    from fingertip_grasp_ros.core.hand.bullet import pybullet
    from scipy.spatial.transform import Rotation
    turn, _ = Rotation.align_vectors([up], [[0.0, 0.0, 1.0]])
    centre = near - (near @ up + offset) * up - 0.01 * up
    slab = pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=[0.3, 0.3, 0.01],
                                      rgbaColor=[0.6, 0.62, 0.65, 1.0], physicsClientId=client)
    pybullet.createMultiBody(0, -1, slab, basePosition=centre.tolist(),
                             baseOrientation=turn.as_quat().tolist(), physicsClientId=client)


def render_trace(trace, path: str, title: str = '') -> None:
    """Write a PNG plot of Psi, Q and R over Algorithm 1's iterations (paper Fig. 13), with the
    levels marked.

    Parameters
    ----------
    trace : list of (level, psi, quality, residual)
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    trace = np.asarray(trace, dtype=float).reshape(-1, 4)
    figure, ax = plt.subplots(figsize=(8, 4), dpi=100)
    steps = np.arange(len(trace))
    ax.plot(steps, trace[:, 1], label='Psi = Q + beta R (- gamma D)')
    ax.plot(steps, trace[:, 2], label='Q (search cones)')
    ax.plot(steps, trace[:, 3], label='R')
    changes = np.flatnonzero(np.diff(trace[:, 0]) != 0) + 1
    for change in changes:
        ax.axvline(change, color='0.6', linestyle=':', linewidth=1)
    for start, stop in zip(np.r_[0, changes], np.r_[changes, len(trace)]):
        if stop > start:
            ax.text(0.5 * (start + stop), 1.0, f'level {int(trace[start, 0])}', ha='center',
                    va='bottom', transform=ax.get_xaxis_transform(), fontsize=8)
    ax.set_xlabel('iteration')
    ax.set_ylabel('value')
    ax.legend(loc='lower right', fontsize=8)
    ax.set_title(title, fontsize=9, pad=14)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
