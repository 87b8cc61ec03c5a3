"""The reach's diff IK with the joint-space turn played on the same arm command port."""

from __future__ import annotations

import numpy as np

from drake_grasp.pipeline.sequencer import TURN
from drake_grasp.reach.diff_ik import SOLVED, PalmDiffIK


class PipelineDiffIK(PalmDiffIK):
    """:class:`~drake_grasp.reach.diff_ik.PalmDiffIK` that, while the sequencer is in ``turn``,
    commands the planned :class:`~drake_grasp.pipeline.turn.JointMove` instead of solving
    the QP: each tick its state (commanded q, v) becomes the move's at the next tick, so
    when the ``turn`` ends the diff IK continues from the move's goal, at rest. Outside
    ``turn`` it is the parent system unchanged.

    Ports: the parent's (same order), then input ``phase`` (4): the sequencer's.

    Args:
        move: the JointMove (None: never in ``turn``; the parent's behaviour).
        other arguments: :class:`PalmDiffIK`'s.
    """

    def __init__(self, kinematics, hand_q, q_nominal, *, move=None, **kwargs):
        super().__init__(kinematics, hand_q, q_nominal, **kwargs)
        self._move = move
        self._phase_in = self.DeclareVectorInputPort("phase", 4)

    def _update(self, context, discrete_state) -> None:
        phase, start = self._phase_in.Eval(context)[:2]
        if self._move is None or int(phase) != TURN:
            super()._update(context, discrete_state)
            return
        q, v = self._move.sample(context.get_time() + self._period - float(start))
        clear = self._clearance.distances(q) if self._clearance is not None else []
        discrete_state.get_mutable_vector(self._x).SetFromVector(np.r_[q, v, SOLVED, clear])
