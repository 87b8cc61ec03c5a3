"""The planar Preshape Jacobians of the preshape paper §4 (Appendices A and B): a
two-finger planar hand of the papers' 2-link fingers.

The appendices are OCR-damaged and are not transcribed; the Jacobians here are the
general construction of :mod:`.preshape` applied to three couplings, derived from the
finger kinematics (second derivatives of the forward kinematics) and checked against
central finite differences in ``tests/enclose/test_enclose_preshape2d.py``.

=================  ===================================  ============  ==================
preshape           slave 2 follows                      s_div         s_curl (v and r)
=================  ===================================  ============  ==================
unilateral pinch   nothing (static opposing finger)     (1, 0)        (1, 0)
pinch              mirror of the master fingertip       (1, 1)        (0, 0): hand curl 0
hook               x-mirror of master joint ``j``       (1, 1)        (1, -1)
=================  ===================================  ============  ==================

With the unilateral pinch the Preshape Jacobian is the master's own momentum Jacobian
``dG/dq``. The pinch imposes the paper's constraints ``(curl v)^H = (curl r)^H = 0`` and
sums the flux of both fingers; the mirrored slave ``v_2 = M v_1`` is trace- and
curl-free as a function of the master's position, so the pinch Jacobian is the master's
with the curling part of its velocity gradient removed. The hook couples the slave
fingertip to master joint ``j`` (``r_2x = r_jx``, ``r_2y = -r_jy``, §4.3), which makes its
flux and curls configuration dependent.

**Curl signs.** The paper writes the hook's hand curl as ``curl_2 - curl_1``. The
orientation of the hand's link slice is a convention; we keep the paper's *relative*
sign (slave against master) and orient the hand curl with the master's own curl, so
that the Preshape Jacobian reduces to the finger's when the slave contribution
vanishes: ``s = (1, -1)`` for (master, slave). The paper's overall sign turns the
master's Newton direction against its own curl (twice the knots, ``docs/enclose.md`` §5).
"""

from __future__ import annotations

import numpy as np

from drake_grasp.enclose.planar_finger import PlanarFinger
from drake_grasp.enclose.preshape import Coupling, Preshape

MIRROR_Y_AXIS = np.diag([-1.0, 1.0])  # x -> -x: the symmetric second finger of a pinch
MIRROR_X_AXIS = np.diag([1.0, -1.0])  # y -> -y: the hook coupling r_2y = -r_jy

_I2 = np.eye(2)
_Z2 = np.zeros((2, 2))


def planar_hand(width: float = 1.0, lengths=(1.0, 1.0)) -> tuple[PlanarFinger, PlanarFinger]:
    """Two 2-link fingers hanging along ``-y``, bases ``width`` apart (m); finger 2 is the
    mirror image of finger 1 about ``x = 0``."""
    f1 = PlanarFinger((-0.5 * width, 0.0), lengths, name="finger1")
    f2 = PlanarFinger((0.5 * width, 0.0), lengths, mirror=True, name="finger2")
    return f1, f2


def unilateral_pinch(slave: PlanarFinger, q_master0, q_slave0) -> Preshape:
    """One finger closes against a static one: ``J_x = dG_m/dq_m``."""
    return Preshape("unilateral_pinch", (1.0, 0.0), (1.0, 0.0), (1.0, 0.0), (_I2, _Z2),
                    (Coupling(slave, np.asarray(q_slave0, float), _Z2, None),),
                    np.asarray(q_master0, float))


def pinch(slave: PlanarFinger, q_master0, q_slave0) -> Preshape:
    """Symmetric pinch: the slave fingertip mirrors the master's, hand curls vanish."""
    return Preshape("pinch", (1.0, 1.0), (0.0, 0.0), (0.0, 0.0), (_I2, _Z2),
                    (Coupling(slave, np.asarray(q_slave0, float), MIRROR_Y_AXIS, None),),
                    np.asarray(q_master0, float))


def hook(slave: PlanarFinger, q_master0, q_slave0, joint: int = 1) -> Preshape:
    """Hook: slave fingertip coupled to master joint ``joint`` (default the last, N-1)."""
    return Preshape("hook", (1.0, 1.0), (1.0, -1.0), (1.0, -1.0), (_I2, _Z2),
                    (Coupling(slave, np.asarray(q_slave0, float), MIRROR_X_AXIS, joint),),
                    np.asarray(q_master0, float))
