"""Demonstration files: loading, validation and tracking-dropout handling.

A demonstration is a ``.npz`` or ``.json`` file with the fields (SI units; world frame W):

* ``t`` (T,) s, strictly increasing, T ≥ 10;
* ``keypoints`` (T, 21, 3) m, MediaPipe order; NaN entries are tracking dropouts; optional if
  ``glove`` and ``wrist`` are given (then they are computed by the hand model);
* ``glove`` (T, 20) rad and ``wrist`` (T, 4, 4) X_WH, optional, together;
* ``object``: a catalogue name, or ``{"mesh": path, "mass": kg[, "scale": s]}`` (a JSON string
  in a ``.npz``); ``object_pose`` (4, 4) X_WO at t[0], or (T, 4, 4) per frame;
* ``hand`` ``right`` (default) or ``left``; ``hand_length`` m (optional; else estimated);
* ``distractors`` (optional): other objects on the table, ``[{"object": ..., "pose": 4x4}]``;
* ``labels`` (optional): ``{"grasp_class": ..., "breakpoints_s": [b1, b2, b3]}`` (the ground
  truth of generated demonstrations; never read by the method).

Dropouts: each keypoint coordinate is linearly interpolated in time across its NaN gaps
(nearest valid value before the first and after the last valid sample); :attr:`Demo.dropped`
marks the frames that had any NaN. A file with more than half its frames dropped, or a
keypoint never seen, is rejected. Every error is an :class:`InvalidInputError` naming the field.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from drake_grasp.errors import InvalidInputError

__all__ = ["Demo", "ObjectSpec", "load_demo", "save_demo", "validate_demo"]

MAX_DROPPED_FRACTION = 0.5


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """A catalogue object (``name``) or a mesh file (``mesh``, ``mass`` kg, ``scale``)."""

    name: str | None = None
    mesh: str | None = None
    mass: float | None = None
    scale: float = 1.0

    def load(self):
        """The :class:`~drake_grasp.objects.GraspObject`."""
        from drake_grasp.objects import get_object, load_mesh_object

        return get_object(self.name) if self.name else load_mesh_object(self.mesh, self.mass, scale=self.scale)

    def to_json(self):
        return self.name if self.name else {"mesh": self.mesh, "mass": self.mass, "scale": self.scale}


@dataclasses.dataclass
class Demo:
    """A validated demonstration (module docstring for the fields)."""

    t: np.ndarray
    keypoints: np.ndarray  # (T, 21, 3), finite after dropout filling
    object: ObjectSpec
    object_pose: np.ndarray  # (T, 4, 4); a single pose is repeated (the object moves with the hand later)
    object_pose_given_per_frame: bool
    hand: str = "right"
    hand_length: float | None = None
    glove: np.ndarray | None = None
    wrist: np.ndarray | None = None
    dropped: np.ndarray = None  # (T,) bool
    distractors: list = dataclasses.field(default_factory=list)  # [(ObjectSpec, (4, 4))]
    labels: dict = dataclasses.field(default_factory=dict)
    source: str = ""


def _array(raw, name: str, shape: tuple, *, allow_nan: bool = False) -> np.ndarray:
    try:  # JSON null (a dropout) becomes NaN
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"demo field {name!r} must be numeric with shape {shape}") from None
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        raise InvalidInputError(f"demo field {name!r} must have shape {shape}; got {a.shape}")
    bad = ~np.isfinite(a) if not allow_nan else np.isinf(a)
    if bad.any():
        raise InvalidInputError(f"demo field {name!r} has {int(bad.sum())} non-finite values"
                                + (" (NaN is allowed only in keypoints)" if not allow_nan else " (inf)"))
    return a


def _pose(raw, name: str, T: int) -> tuple[np.ndarray, bool]:
    a = np.asarray(raw, dtype=float) if not isinstance(raw, np.ndarray) else raw.astype(float)
    if a.shape == (4, 4):
        a, per_frame = np.broadcast_to(a, (T, 4, 4)).copy(), False
    elif a.shape == (T, 4, 4):
        per_frame = True
    else:
        raise InvalidInputError(f"demo field {name!r} must have shape (4, 4) or ({T}, 4, 4); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"demo field {name!r} must be finite")
    R = a[:, :3, :3]
    if (np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max() > 1e-3 or np.abs(np.linalg.det(R) - 1).max() > 1e-3
            or np.abs(a[:, 3] - [0, 0, 0, 1]).max() > 1e-9):
        raise InvalidInputError(f"demo field {name!r} must hold rigid transforms (orthonormal rotation, "
                                "det +1, last row 0 0 0 1)")
    return a, per_frame


def _object(raw, name: str = "object") -> ObjectSpec:
    from drake_grasp.objects import object_names

    if isinstance(raw, np.ndarray):
        raw = raw.item() if raw.shape == () else raw.tolist()
    if isinstance(raw, str) and raw.lstrip().startswith("{"):
        raw = json.loads(raw)
    if isinstance(raw, str):
        if raw not in object_names():
            raise InvalidInputError(f"demo field {name!r}: unknown object {raw!r}; valid: {', '.join(object_names())}"
                                    " or {\"mesh\": path, \"mass\": kg}")
        return ObjectSpec(name=raw)
    if isinstance(raw, dict) and "mesh" in raw:
        mass = raw.get("mass")
        if not isinstance(mass, (int, float)) or not np.isfinite(mass) or mass <= 0:
            raise InvalidInputError(f"demo field {name!r}: a mesh object needs a positive 'mass' in kg; got {mass!r}")
        return ObjectSpec(mesh=str(raw["mesh"]), mass=float(mass), scale=float(raw.get("scale", 1.0)))
    raise InvalidInputError(f"demo field {name!r} must be a catalogue name or {{\"mesh\": path, \"mass\": kg}}; "
                            f"got {raw!r}")


def fill_dropouts(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation in time over NaN entries; returns (filled, dropped-frame mask)."""
    kp = keypoints.copy()
    T = len(kp)
    dropped = np.isnan(kp).any(axis=(1, 2))
    if dropped.sum() > MAX_DROPPED_FRACTION * T:
        raise InvalidInputError(f"demo field 'keypoints': {int(dropped.sum())} of {T} frames have dropouts "
                                f"(at most {int(MAX_DROPPED_FRACTION * 100)} % allowed)")
    flat = kp.reshape(T, -1)
    frames = np.arange(T)
    for j in np.flatnonzero(np.isnan(flat).any(axis=0)):
        ok = ~np.isnan(flat[:, j])
        if not ok.any():
            raise InvalidInputError(f"demo field 'keypoints': keypoint {j // 3} is never tracked")
        flat[:, j] = np.interp(frames, frames[ok], flat[ok, j])
    return flat.reshape(kp.shape), dropped


def validate_demo(fields: dict, source: str = "") -> Demo:
    """A :class:`Demo` from raw fields (a loaded npz/json mapping)."""
    from drake_grasp.mapping.hand_model import forward_keypoints, glove_limits

    if "t" not in fields:
        raise InvalidInputError("demo field 't' is missing (frame times, s)")
    t = _array(fields["t"], "t", (None,))
    T = len(t)
    if T < 10 or np.any(np.diff(t) <= 0):
        raise InvalidInputError(f"demo field 't' must be strictly increasing with at least 10 frames; got {T} frames")
    hand = str(np.asarray(fields.get("hand", "right")))
    if hand not in ("right", "left"):
        raise InvalidInputError(f"demo field 'hand' must be 'right' or 'left'; got {hand!r}")
    length = fields.get("hand_length")
    if length is not None:
        length = float(np.asarray(length))
        if not 0.10 <= length <= 0.30:
            raise InvalidInputError(f"demo field 'hand_length' must be in [0.10, 0.30] m; got {length}")
    glove = wrist = None
    if ("glove" in fields) != ("wrist" in fields):
        raise InvalidInputError("demo fields 'glove' and 'wrist' go together; got only "
                                + ("'glove'" if "glove" in fields else "'wrist'"))
    if "glove" in fields:
        glove = _array(fields["glove"], "glove", (T, 20))
        lo, hi = glove_limits()
        if np.any(glove < lo - 0.05) or np.any(glove > hi + 0.05):
            raise InvalidInputError("demo field 'glove' has angles outside the hand model's ranges "
                                    "(drake_grasp/mapping/README.md)")
        wrist, _ = _pose(fields["wrist"], "wrist", T)
    if "keypoints" in fields:
        kp = _array(fields["keypoints"], "keypoints", (T, 21, 3), allow_nan=True)
    elif glove is not None:
        kp = forward_keypoints(glove, wrist, length=length or 0.19, hand=hand)
    else:
        raise InvalidInputError("demo field 'keypoints' is missing (or give 'glove' with 'wrist')")
    kp, dropped = fill_dropouts(kp)
    if "object" not in fields or "object_pose" not in fields:
        raise InvalidInputError("demo fields 'object' and 'object_pose' are required")
    obj = _object(fields["object"])
    pose, per_frame = _pose(fields["object_pose"], "object_pose", T)
    distractors = []
    raw = fields.get("distractors", [])
    raw = json.loads(str(np.asarray(raw))) if isinstance(raw, (str, np.ndarray)) else raw
    for k, d in enumerate(raw):
        if not isinstance(d, dict) or "object" not in d or "pose" not in d:
            raise InvalidInputError(f"demo field 'distractors[{k}]' must be {{\"object\": ..., \"pose\": 4x4}}")
        distractors.append((_object(d["object"], f"distractors[{k}].object"),
                            _pose(d["pose"], f"distractors[{k}].pose", 1)[0][0]))
    labels = fields.get("labels", {})
    labels = json.loads(str(np.asarray(labels))) if isinstance(labels, (str, np.ndarray)) else dict(labels)
    return Demo(t, kp, obj, pose, per_frame, hand, length, glove, wrist, dropped, distractors, labels, source)


def load_demo(path) -> Demo:
    """Load and validate a ``.npz`` or ``.json`` demonstration (module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"demo file not found: {path}")
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                fields = {k: z[k] for k in z.files}
        elif path.suffix == ".json":
            fields = json.loads(path.read_text())
            if not isinstance(fields, dict):
                raise InvalidInputError(f"{path}: a demo JSON file must hold an object")
        else:
            raise InvalidInputError(f"demo file must be .npz or .json; got {path.name}")
    except (OSError, ValueError) as e:
        if isinstance(e, InvalidInputError):
            raise
        raise InvalidInputError(f"cannot read demo file {path}: {e}") from None
    return validate_demo(fields, str(path))


def save_demo(path, fields: dict) -> Path:
    """Write raw demo fields as a compressed ``.npz`` (dicts and lists as JSON strings)."""
    path = Path(path)
    out = {}
    for k, v in fields.items():
        out[k] = np.array(json.dumps(v)) if isinstance(v, (dict, list)) else np.asarray(v)
        if out[k].dtype == np.float64 and k in ("keypoints", "glove", "wrist", "object_pose"):
            out[k] = out[k].astype(np.float32)
    np.savez_compressed(path, **out)
    return path
