"""The ``fingertip-grasp`` command line and its helpers."""
