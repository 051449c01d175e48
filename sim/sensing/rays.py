"""Vertical rays through the flight band, cast with pybullet's ``rayTestBatch`` in batches it accepts."""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

#: pybullet refuses batches larger than this many rays.
MAX_BATCH = 16384


def cast_down(client: BulletClient, x: np.ndarray, y: np.ndarray, z_top: float, z_bottom: float,
              mask: int) -> np.ndarray:
    """Cast a vertical ray down through each point.

    Parameters
    ----------
    client : BulletClient
    x, y : ndarray, shape (n,), m
        Where the rays go down.
    z_top, z_bottom : float, m
        Where each ray starts and ends.
    mask : int
        Collision filter mask: the groups the rays may hit (-1: any body).

    Returns
    -------
    ndarray of bool, shape (n,)
        Whether the ray at each (x, y) meets a body of collision group ``mask``.
    """
    n = len(x)
    frm = np.empty((n, 3))
    frm[:, 0], frm[:, 1], frm[:, 2] = x, y, z_top
    to = frm.copy()
    to[:, 2] = z_bottom
    # pybullet silently returns nothing for numpy arrays: it needs lists.
    frm_l, to_l = frm.tolist(), to.tolist()
    out = np.empty(n, dtype=bool)
    for a in range(0, n, MAX_BATCH):
        res = client.rayTestBatch(frm_l[a:a + MAX_BATCH], to_l[a:a + MAX_BATCH], numThreads=1,
                                  collisionFilterMask=mask)
        out[a:a + len(res)] = np.fromiter((r[0] >= 0 for r in res), dtype=bool, count=len(res))
    return out
