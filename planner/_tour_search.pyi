"""Signatures of the compiled order search (planner/_tour_search.c); planner.tour_search is its interface."""

import numpy as np

def local_search(
    pts: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    rev: np.ndarray,
    near_ptr: np.ndarray,
    near_idx: np.ndarray,
    start_near: np.ndarray,
    seeds: np.ndarray,
    budget_s: float,
    or3: bool,
    /,
) -> tuple[bool, float]: ...
def kick_search(
    pts: np.ndarray,
    start: np.ndarray,
    order: np.ndarray,
    rev: np.ndarray,
    near_ptr: np.ndarray,
    near_idx: np.ndarray,
    start_near: np.ndarray,
    kicks: int,
    seed: int,
    tolerance_m: float,
    span: int,
    budget_s: float,
    /,
) -> tuple[int, int]: ...
