"""Geometry every step shares: point clouds, triangle meshes, rigid transforms, the surface
reconstructed from a cloud, and a buffer of timed transforms between frames."""
