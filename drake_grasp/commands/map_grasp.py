"""``drake-grasp map-grasp DEMO``: segment a human demonstration, identify the grasped object,
recognise the grasp (contact web, virtual fingers, cohesive index, class) and assign the virtual
fingers to the Allegro fingers (docs/mapping.md)."""

from __future__ import annotations

import json
import time
from pathlib import Path

NAME = "map-grasp"
HELP = "segment a human demonstration (.npz/.json), recognise its grasp and map its virtual fingers to the Allegro"


def add_arguments(p) -> None:
    p.add_argument("demo", type=Path, help="a demonstration file (format: docs/mapping.md)")
    p.add_argument("--contacts", action="store_true", help="include the contact web in the JSON")
    p.add_argument("--json", action="store_true", help="print only the JSON line")


def run(args) -> int:
    from drake_grasp.mapping import ObjectSurface, identify_grasped_object, load_demo, motion_profiles, segment_task
    from drake_grasp.mapping.recognition import recognise

    t0 = time.perf_counter()
    demo = load_demo(args.demo)
    profiles = motion_profiles(demo.t, demo.keypoints, hand=demo.hand)
    seg = segment_task(profiles)  # TaskFailedError (exit 1) when there is no grasp and release
    objects = [(demo.object, demo.object_pose[seg.frames[0]])] + list(demo.distractors)
    surfaces = [(ObjectSurface(spec.load()), X) for spec, X in objects]
    k, distances = identify_grasped_object(profiles.centroid[seg.frames[1] - 1], surfaces)
    grasp = recognise(demo, seg, surfaces[k][0]) if k == 0 else None
    out = {"demo": str(args.demo), "frames": len(demo.t), "dropped_frames": int(demo.dropped.sum()),
           "segments": {"breakpoints_s": [round(x, 3) for x in seg.times], "breakpoint_frames": list(seg.frames)},
           "grasped_object": objects[k][0].to_json(), "object_distances_m": [round(d, 4) for d in distances]}
    if grasp is None:
        out["error"] = "the grasped object is a distractor, whose motion the demonstration does not give"
    else:
        js = grasp.to_json()
        if not args.contacts:
            js.pop("contacts")
        out.update(js)
    out["mapping_time_s"] = round(time.perf_counter() - t0, 3)
    print(json.dumps(out))
    if not args.json and grasp is not None:
        vfs = "; ".join(f"{r['vf']} {'+'.join(r['human'])} -> {'+'.join(r['allegro'])} (C {r['cohesive_index']:.2f})"
                        for r in out["allegro_mapping"])
        print(f"{demo.object.to_json()}: {out['grasp_class']} (grasp cohesive index {out['cohesive_index']:.2f}); "
              f"breakpoints {', '.join(f'{x:.2f}' for x in seg.times)} s; {vfs}")
    return 0 if grasp is not None else 1
