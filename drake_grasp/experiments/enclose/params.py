"""The numbers of the enclose experiment (SI units), in one place; ``docs/enclose.md`` §11."""

from __future__ import annotations

import numpy as np

SQUEEZE = 0.001  # m: planned fingertip path beyond the master's first touch (aim_at_surface)
MIN_DEPTH = 0.0005  # m: the final configuration penetrates the object at least this deep
COLLISION_MARGIN = 0.001  # m: fingers stay this far apart along a setup's planned path
SLAVE_STANDOFF = 0.004  # m: slaves stop this far out, so the master's is the first touch
SLAVE_STANDOFFS = (SLAVE_STANDOFF, 0.008, 0.012)  # m: tried in turn where a slave's path grazes the object
START_CLEARANCE = 0.002  # m: every hand geometry starts at least this far from the object
SLAVE_CLEARANCE = 0.0005  # m: non-master geometries stay this far from the object on the whole path
ARRIVAL_LENGTH = 0.002  # m: the master's arrival direction is its path's chord over this length
HEAD_ON = 0.7  # at the front palm pose the master first must arrive within acos(0.7) = 46 deg of the normal
SETTLE_TIME = 0.2  # s: the station settles this long, the hand held at its start, before a run
IMPULSE_WINDOW = 0.020  # s
PINCH_TIP = np.array([0.09, 0.16])  # m: (x, z) in H of the index tip at a head-on pinch contact
OPEN_HAND = np.array([0.0, 0.05, 0.1, 0.1] * 3 + [1.396, 0.35, 0.0, 0.0])
DISTAL_LINK = {"index": "link_3", "middle": "link_7", "ring": "link_11", "thumb": "link_15"}
