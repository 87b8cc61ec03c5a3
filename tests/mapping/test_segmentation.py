"""Task segmentation (§VI.B) on a synthetic demonstration, and the grasped object (§VI.C)."""

import numpy as np
import pytest

from drake_grasp.errors import TaskFailedError
from drake_grasp.mapping import ObjectSurface, identify_grasped_object, motion_profiles, segment_task, validate_demo
from drake_grasp.mapping.generate_demos import make_demo
from drake_grasp.mapping.grasp_recipes import RECIPES
from drake_grasp.mapping.segmentation import polygon_area
from drake_grasp.objects import get_object


def test_polygon_area_of_a_square():
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float) * 0.1
    assert polygon_area(sq) == pytest.approx(0.01)


@pytest.fixture(scope="module")
def demo():
    recipe = next(r for r in RECIPES if r.grasp_class == "pinch")
    return validate_demo(make_demo(recipe, seed=3, noise=0.005))


def test_breakpoints_within_three_frames(demo):
    seg = segment_task(motion_profiles(demo.t, demo.keypoints))
    err = np.abs(np.array(seg.times) - demo.labels["breakpoints_s"]) / np.median(np.diff(demo.t))
    assert np.all(err <= 3), err
    assert seg.phase_of(0) == "pre-grasp" and seg.phase_of(len(demo.t) - 1) == "release"


def test_no_grasp_is_a_task_failure(demo):
    still = np.repeat(demo.keypoints[:1], len(demo.t), axis=0)
    still = still + np.linspace(0, 0.3, len(demo.t))[:, None, None] * [1, 0, 0]  # one motion, no stops
    with pytest.raises(TaskFailedError, match="still interval"):
        segment_task(motion_profiles(demo.t, still))


def test_grasped_object_is_the_nearest(demo):
    seg = segment_task(motion_profiles(demo.t, demo.keypoints))
    prof = motion_profiles(demo.t, demo.keypoints)
    candidates = [(ObjectSurface(get_object(demo.object.name)), demo.object_pose[0])]
    candidates += [(ObjectSurface(spec.load()), X) for spec, X in demo.distractors]
    k, d = identify_grasped_object(prof.centroid[seg.frames[1] - 1], candidates)
    assert k == 0 and d[0] < 0.05 < min(d[1:])
