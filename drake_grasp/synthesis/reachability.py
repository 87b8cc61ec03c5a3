"""The reachability table T: contacts -> (joint configuration, residual R) (HFTS Eqs. 10–12).

Offline, ``num_samples`` Allegro configurations are drawn uniformly within the joint
limits of thumb, index and middle (12 joints; ring straight,
:data:`~drake_grasp.models.allegro_fk.RING_OPEN`). For
each the numpy FK (:mod:`drake_grasp.models.allegro_fk`) gives the three fingertip
sphere centres c_f and pad directions d_f in the hand frame. A sample is kept when

* **adaptability** (Eq. 12) A = Σ_f sqrt(det(J̃_f J̃_fᵀ)) >= ``min_adaptability``
  (default 0.008 m²/rad², about the 10th percentile of uniform samples), with J̃_f the
  fingertip Jacobian projected onto the plane normal to the pad direction d_f (the
  hand-side normal, which equals the contact normal when R is small);
* the three tip spheres are apart (centre distance > 2 r + 2 mm), and
* every pad faces the centroid of the three tips, d_f · (c̄ − c_f) > 0. On a convex
  object this is necessary for the pads to touch it (the inward normal at a contact
  points into the object, and the centroid of the contacts lies inside); it removes
  the ~60 % of samples whose fingers point away from each other.

Each kept entry also carries a **clearance** flag, a geometric prior for the
hand-versus-object check: the object is unknown offline, so it is stood in for by the
region a convex object touching these contacts could occupy near them, the
intersection of the three contact half-spaces {x: d_f · (x − p_f) >= 0} (p_f = c_f + r d_f)
with the ball around the contacts' centroid through the farthest contact. An entry is
clear when no point of the finger links (joint origins and segment midpoints of thumb,
index, middle and the straight ring finger) lies in that region (~17 % of entries).
The lookup adds ``unclear_cost`` (m, default 4 mm) to the residual of entries that are
not clear when it ranks matches, so a clear configuration wins unless it fits worse
by more than that; the R it returns is the true residual.

**Encoding** C (Eq. 10, invariant to rigid motions of the three contacts): the three
tip distances |c_t − c_i|, |c_t − c_m|, |c_i − c_m| (m), then the pad directions
expressed in the frame of the tip triangle (x along thumb→index, z along the triangle
normal (c_i − c_t) × (c_m − c_t)), scaled by ``normal_weight`` (m per unit vector; default
0.005 m, so a 0.2 rad normal mismatch costs like a 1 mm position mismatch; the
refinement turns the pads afterwards): 12 numbers.
It is not mirror-invariant on purpose: the hand is chiral. The residual R is the
Euclidean distance between encodings, in m. An object grasp λ with contact points p_f
and outward normals n_f is encoded with the centres the fingertips must reach,
c_f = p_f + r n_f, and pads d_f = −n_f.

**Lookup** (Eq. 11 with the priority of Eq. 14): the ``k`` nearest table entries ranked by
R' = R + ``unclear_cost`` · [not clear]; among the near-equal ones,
R' <= R'_min (1 + ``tie_relative``) + ``tie_tolerance`` (defaults 10 % and 0.5 mm), the
most adaptable wins.

The KD-tree (``cKDTree``, leaf size 64) is searched exactly by default; one code takes a
lean path without the batch bookkeeping (same ranking). The exact 16-NN search itself is
most of a single query's ~100 µs; ``eps`` > 0 (approximate, R still the true distance)
halves it.

The table is cached on disk in :func:`drake_grasp.paths.cache_dir` under a name that
hashes the build parameters and the hand's description and FK modules
(:data:`HAND_SOURCES`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from drake_grasp.errors import InvalidInputError
from drake_grasp.paths import cache_dir
from drake_grasp.models import allegro, allegro_fk
from drake_grasp.models.allegro import GRASP_FINGERS, TIP_RADIUS
from drake_grasp.models.allegro_fk import allegro_fingers, finger_jacobian, finger_link_points
from drake_grasp.synthesis.quality import cross3

__all__ = ["ReachabilityTable", "build_reachability_table", "encode_contacts", "encode_tips",
           "load_or_build_table", "tangent_adaptability"]

ENCODING_VERSION = 2
DEFAULT_SAMPLES = 1_000_000
MIN_ADAPTABILITY = 0.008  # m²/rad²
NORMAL_WEIGHT = 0.005  # m
_CHUNK = 100_000
# The hand description and its FK: the cache key hashes them, so a changed number rebuilds the table.
HAND_SOURCES = (allegro.__file__, allegro_fk.__file__)


def encode_tips(centres: np.ndarray, pads: np.ndarray, normal_weight: float = NORMAL_WEIGHT) -> np.ndarray:
    """C for fingertip centres and pad directions (…, 3, 3), finger order thumb, index, middle.

    Returns (…, 12): three distances (m) and the three pads in the tip-triangle frame
    times ``normal_weight`` (m). Collinear tips get an arbitrary but finite frame.
    """
    c = np.asarray(centres, float)
    d = np.asarray(pads, float)
    e_ti = c[..., 1, :] - c[..., 0, :]
    e_tm = c[..., 2, :] - c[..., 0, :]
    e_im = c[..., 2, :] - c[..., 1, :]
    dist = np.stack([np.linalg.norm(e_ti, axis=-1), np.linalg.norm(e_tm, axis=-1),
                     np.linalg.norm(e_im, axis=-1)], axis=-1)
    x = e_ti / np.maximum(dist[..., :1], 1e-12)
    z = cross3(e_ti, e_tm)
    z = z / np.maximum(np.linalg.norm(z, axis=-1, keepdims=True), 1e-12)
    y = cross3(z, x)
    frame = np.stack([x, y, z], axis=-2)  # rows: local axes in the input frame
    local = np.einsum("...ij,...fj->...fi", frame, d)
    return np.concatenate([dist, normal_weight * local.reshape(local.shape[:-2] + (9,))], axis=-1)


def encode_contacts(points: np.ndarray, normals: np.ndarray, radius: float = TIP_RADIUS,
                    normal_weight: float = NORMAL_WEIGHT) -> np.ndarray:
    """C of object contacts (…, 3, 3) with outward normals: tips at p + r n, pads −n."""
    p = np.asarray(points, float)
    n = np.asarray(normals, float)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return encode_tips(p + radius * n, -n, normal_weight)


def tangent_adaptability(jac: np.ndarray, pad: np.ndarray) -> np.ndarray:
    """One finger's term of HFTS Eq. 12: sqrt(det(J̃ J̃ᵀ)), J̃ = J projected normal to ``pad``.

    Args:
        jac: (N, 3, n) translational fingertip Jacobians (m/rad).
        pad: (N, 3) unit normals of the contact (the pad direction).
    """
    helper = np.where(np.abs(pad[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(pad, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(pad, t1)
    a = np.einsum("ni,nij->nj", t1, jac)
    b = np.einsum("ni,nij->nj", t2, jac)
    aa, bb, ab = (a * a).sum(1), (b * b).sum(1), (a * b).sum(1)
    return np.sqrt(np.clip(aa * bb - ab * ab, 0.0, None))


@dataclasses.dataclass
class ReachabilityTable:
    """Kept configurations with their fingertips, encodings and adaptability.

    Attributes:
        q: (N, 12) joint angles (rad), thumb j12–15, index j0–3, middle j4–7.
        centres: (N, 3, 3) tip sphere centres in the hand frame H (m), thumb/index/middle.
        pads: (N, 3, 3) pad directions in H.
        codes: (N, 12) encodings C.
        adaptability: (N,) A of Eq. 12 (m²/rad²).
        clear: (N,) bool, the clearance prior (module doc).
        num_samples: configurations drawn; build_seconds: build time (s).
    """

    q: np.ndarray
    centres: np.ndarray
    pads: np.ndarray
    codes: np.ndarray
    adaptability: np.ndarray
    clear: np.ndarray
    num_samples: int
    seed: int
    min_adaptability: float
    normal_weight: float
    build_seconds: float = 0.0
    tie_tolerance: float = 0.0005  # m
    tie_relative: float = 0.1
    unclear_cost: float = 0.004  # m
    k: int = 16
    leafsize: int = 64
    tree: cKDTree = dataclasses.field(default=None, repr=False)

    def __post_init__(self):
        if self.tree is None:
            # Larger leaves than the default 16: fewer node visits per 12-D query (measured
            # ~1.3x faster single queries at 64 on the 10^6-sample table, same answers).
            self.tree = cKDTree(self.codes, leafsize=self.leafsize)
        self._k = min(self.k, len(self))
        self._unclear_costs = np.where(self.clear, 0.0, self.unclear_cost)

    def __len__(self) -> int:
        return len(self.q)

    def lookup(self, points: np.ndarray, normals: np.ndarray, *, eps: float = 0.0,
               k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """T(λ) for B grasps: contacts (B, 3, 3) or (3, 3), outward normals, object frame.

        Args:
            eps: approximate KD search (``cKDTree.query``'s eps): the entries found are
                within (1 + eps) of the true nearest distances, about 5x faster at 0.5.
                R is always the true distance to the returned entry.
            k: nearest entries among which the most adaptable near-equal one is taken
                (default the table's ``k``); fewer is faster.

        Returns:
            indices into the table (B,) and residuals R (B,) in m (scalars for one grasp).
        """
        codes = encode_contacts(points, normals, normal_weight=self.normal_weight)
        return self.lookup_codes(codes, eps=eps, k=k)

    def lookup_codes(self, codes: np.ndarray, *, eps: float = 0.0, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """T for encodings (12,) or (B, 12); see :meth:`lookup`. One code takes a lean path."""
        if codes.ndim == 1 and k is None:
            return self._lookup_one(codes, eps)
        codes = np.atleast_2d(codes)
        if not np.all(np.isfinite(codes)):
            raise InvalidInputError("reachability lookup: contacts must be finite")
        order, dist, idx = self._ranked(codes, eps, k)
        rows = np.arange(len(codes))
        return idx[rows, order[:, 0]], dist[rows, order[:, 0]]

    def _lookup_one(self, code: np.ndarray, eps: float) -> tuple[int, float]:
        """:meth:`lookup_codes` for one code without the batch bookkeeping (same ranking)."""
        if not np.isfinite(code.sum()):
            raise InvalidInputError("reachability lookup: contacts must be finite")
        dist, idx = self.tree.query(code, k=self._k, eps=eps)
        cost = dist + self._unclear_costs[idx]
        near = np.flatnonzero(cost <= cost.min() * (1.0 + self.tie_relative) + self.tie_tolerance)
        best = near[np.argmax(self.adaptability[idx[near]])]  # most adaptable of the near-equal ones
        return int(idx[best]), float(dist[best])

    def alternatives(self, points: np.ndarray, normals: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
        """For one grasp (3, 3): up to ``count`` table entries in lookup order, and their R (m)."""
        codes = encode_contacts(points, normals, normal_weight=self.normal_weight)[None]
        order, dist, idx = self._ranked(codes)
        sel = order[0, :count]
        return idx[0, sel], dist[0, sel]

    def _ranked(self, codes: np.ndarray, eps: float = 0.0, k: int | None = None):
        """Per query, the k nearest entries in lookup order (argsort indices), distances, indices."""
        k = min(self.k if k is None else int(k), len(self))
        dist, idx = self.tree.query(codes, k=k, eps=eps)
        dist, idx = dist.reshape(len(codes), k), idx.reshape(len(codes), k)
        cost = dist + self.unclear_cost * ~self.clear[idx]
        near = cost <= cost.min(axis=1, keepdims=True) * (1.0 + self.tie_relative) + self.tie_tolerance
        # Near-equal: most adaptable first; the rest by cost.
        key_near = np.where(near, -self.adaptability[idx], np.inf)
        order = np.lexsort((cost, key_near), axis=1)
        return order, dist, idx

    def save(self, path: Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, q=self.q, centres=self.centres, pads=self.pads, codes=self.codes,
                 adaptability=self.adaptability, clear=self.clear,
                 meta=np.array([self.num_samples, self.seed, self.min_adaptability, self.normal_weight,
                                self.build_seconds], float))
        tmp.replace(path)
        return path

    @classmethod
    def load(cls, path: Path) -> ReachabilityTable:
        with np.load(path) as data:
            meta = data["meta"]
            return cls(q=data["q"], centres=data["centres"], pads=data["pads"], codes=data["codes"],
                       adaptability=data["adaptability"], clear=data["clear"], num_samples=int(meta[0]), seed=int(meta[1]),
                       min_adaptability=float(meta[2]), normal_weight=float(meta[3]),
                       build_seconds=float(meta[4]))


def build_reachability_table(num_samples: int = DEFAULT_SAMPLES, *, seed: int = 0,
                             min_adaptability: float = MIN_ADAPTABILITY,
                             normal_weight: float = NORMAL_WEIGHT, progress: bool = False) -> ReachabilityTable:
    """Sample, filter and encode hand configurations (HFTS Eqs. 10–12); see the module doc.

    Args:
        num_samples: configurations drawn (before filtering).
        seed: seed of the ``numpy.random.Generator``; the same seed gives the same table.
        min_adaptability: threshold on A (m²/rad²).
        normal_weight: the encoding's weight of a unit normal (m).
        progress: show a tqdm progress bar over chunks.
    """
    if int(num_samples) != num_samples or num_samples < 1:
        raise InvalidInputError(f"num_samples must be an integer >= 1; got {num_samples}")
    if not (np.isfinite(min_adaptability) and min_adaptability >= 0):
        raise InvalidInputError(f"min_adaptability must be >= 0 (m²/rad²); got {min_adaptability}")
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    fingers = allegro_fingers()
    lower = np.concatenate([fingers[f].lower for f in GRASP_FINGERS])
    upper = np.concatenate([fingers[f].upper for f in GRASP_FINGERS])
    chunks = range(0, int(num_samples), _CHUNK)
    if progress:
        from tqdm import tqdm

        chunks = tqdm(chunks, desc="reachability table", unit="chunk", total=len(chunks))
    kept = {"q": [], "centres": [], "pads": [], "adaptability": [], "clear": []}
    ring = finger_link_points(fingers["ring"], np.zeros((1, 4)))
    for begin in chunks:
        n = min(_CHUNK, int(num_samples) - begin)
        q = rng.uniform(lower, upper, size=(n, 12))
        cs, ds, adapt, link_points = [], [], np.zeros(n), [np.broadcast_to(ring, (n,) + ring.shape[1:])]
        for k, name in enumerate(GRASP_FINGERS):
            c, d, jac = finger_jacobian(name, q[:, 4 * k:4 * k + 4])
            cs.append(c)
            ds.append(d)
            adapt += tangent_adaptability(jac, d)
            link_points.append(finger_link_points(fingers[name], q[:, 4 * k:4 * k + 4]))
        c, d = np.stack(cs, 1), np.stack(ds, 1)
        apart = np.min([np.linalg.norm(c[:, i] - c[:, j], axis=1) for i, j in ((0, 1), (0, 2), (1, 2))], 0)
        facing = np.all(np.einsum("nfi,nfi->nf", d, c.mean(1, keepdims=True) - c) > 0, axis=1)
        keep = (adapt >= min_adaptability) & (apart > 2 * TIP_RADIUS + 0.002) & facing
        kept["q"].append(q[keep].astype(np.float32))
        kept["centres"].append(c[keep])
        kept["pads"].append(d[keep])
        kept["adaptability"].append(adapt[keep])
        kept["clear"].append(_clearance(c[keep], d[keep], np.concatenate(link_points, axis=1)[keep]))
    arrays = {k: np.concatenate(v) for k, v in kept.items()}
    if len(arrays["q"]) == 0:
        raise InvalidInputError("no sampled configuration passed the filters; lower min_adaptability")
    codes = encode_tips(arrays["centres"], arrays["pads"], normal_weight)
    table = ReachabilityTable(q=arrays["q"], centres=arrays["centres"], pads=arrays["pads"], codes=codes,
                              adaptability=arrays["adaptability"], clear=arrays["clear"], num_samples=int(num_samples), seed=int(seed),
                              min_adaptability=float(min_adaptability), normal_weight=float(normal_weight))
    table.build_seconds = time.perf_counter() - start
    return table


def _clearance(centres: np.ndarray, pads: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) True where no link point lies in the contacts' half-space region near them."""
    p = centres + TIP_RADIUS * pads
    height = np.einsum("nfi,npi->npf", pads, points) - np.einsum("nfi,nfi->nf", pads, p)[:, None, :]
    centroid = p.mean(axis=1)
    radius = np.linalg.norm(p - centroid[:, None], axis=2).max(axis=1)
    near = np.linalg.norm(points - centroid[:, None], axis=2) < radius[:, None]
    return ~np.any((height.min(axis=2) >= 0) & near, axis=1)


def table_path(num_samples: int, seed: int, min_adaptability: float, normal_weight: float) -> Path:
    """Cache file for these parameters (hashes them, the encoding version and :data:`HAND_SOURCES`)."""
    key = hashlib.sha256()
    for source in HAND_SOURCES:
        key.update(Path(source).read_bytes())
    key.update(repr((ENCODING_VERSION, int(num_samples), int(seed), float(min_adaptability),
                     float(normal_weight))).encode())
    return cache_dir() / f"reachability_{int(num_samples)}_{key.hexdigest()[:12]}.npz"


def load_or_build_table(num_samples: int = DEFAULT_SAMPLES, *, seed: int = 0,
                        min_adaptability: float = MIN_ADAPTABILITY, normal_weight: float = NORMAL_WEIGHT,
                        progress: bool = True, cache: bool = True) -> ReachabilityTable:
    """The cached table for these parameters, built (and saved) on first use."""
    path = table_path(num_samples, seed, min_adaptability, normal_weight)
    if cache and path.is_file():
        try:
            return ReachabilityTable.load(path)
        except (OSError, KeyError, ValueError):
            pass  # a truncated or stale file: rebuild it
    table = build_reachability_table(num_samples, seed=seed, min_adaptability=min_adaptability,
                                     normal_weight=normal_weight, progress=progress)
    if cache:
        table.save(path)
    return table
