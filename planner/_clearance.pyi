"""Signatures of the compiled collision lookup (planner/_clearance.c); planner.collision.ObstacleIndex uses it."""

import numpy as np

class VoxelIndex:
    def __init__(
        self,
        origin: np.ndarray,
        voxel_m: float,
        dims: np.ndarray,
        brick_dims: np.ndarray,
        brick_table: np.ndarray,
        voxel_table: np.ndarray,
        offsets: np.ndarray,
        cyl_ids: np.ndarray,
        starts: np.ndarray,
        axes: np.ndarray,
        lengths: np.ndarray,
        radii: np.ndarray,
        /,
    ) -> None: ...
    def clearance(self, pts: np.ndarray, out: np.ndarray, /) -> None: ...
