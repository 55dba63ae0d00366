"""jaas-map: convert MANO, DexH13, gripper and other trajectories into masked JAAS Zarr stores."""

__version__ = "0.1.0"
