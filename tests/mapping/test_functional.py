"""Virtual fingers → Allegro fingers (Table I analog)."""

import numpy as np

from drake_grasp.mapping.functional import allegro_assignment
from drake_grasp.mapping.virtual_fingers import group_virtual_fingers

X, Y = np.eye(3)[:2]


def test_five_fingered_prismatic_keeps_the_table_one_pattern():
    tilt = np.array([np.cos(1.4), np.sin(1.4), 0.0])  # 80° from the others: its own VF
    vfs = group_virtual_fingers({"thumb": -X, "index": tilt, "middle": X, "ring": X, "little": X})
    rows = allegro_assignment(vfs)
    assert [r["human"] for r in rows] == [["thumb"], ["index"], ["middle", "ring", "little"]]
    assert [r["allegro"] for r in rows] == [["thumb"], ["index"], ["middle", "ring"]]


def test_palm_and_fewer_fingers_map_one_to_one():
    vfs = group_virtual_fingers({"thumb": -X, "middle": Y, "ring": X}, palm_normal=Y)
    rows = allegro_assignment(vfs)
    assert rows[0]["allegro"] == ["palm"]
    assert [a for r in rows[1:] for a in r["allegro"]] == ["thumb", "index", "middle"]
