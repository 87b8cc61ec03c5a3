"""Grasp mapping from a human demonstration (Kang & Ikeuchi): the human hand model, the
demonstration format, task segmentation, grasp recognition and the mapping to the Allegro hand.

Reference: docs/mapping.md. The human hand model's sources: drake_grasp/mapping/README.md.
"""

from drake_grasp.mapping.capsules import capsule_names, hand_capsules
from drake_grasp.mapping.demo_io import Demo, ObjectSpec, load_demo, save_demo, validate_demo
from drake_grasp.mapping.hand_ik import glove_from_keypoints
from drake_grasp.mapping.hand_model import (FINGER_NAMES, GLOVE_NAMES, estimate_hand_length, forward_keypoints,
                                            glove_limits, hand_frame, keypoints_in_hand)
from drake_grasp.mapping.segmentation import (Profiles, Segments, identify_grasped_object, motion_profiles,
                                              segment_task)
from drake_grasp.mapping.surface import ObjectSurface

__all__ = [
    "FINGER_NAMES", "GLOVE_NAMES", "Demo", "ObjectSpec", "ObjectSurface", "Profiles", "Segments", "capsule_names",
    "estimate_hand_length", "forward_keypoints", "glove_from_keypoints", "glove_limits", "hand_capsules", "hand_frame",
    "identify_grasped_object", "keypoints_in_hand", "load_demo", "motion_profiles", "save_demo", "segment_task",
    "validate_demo",
]
