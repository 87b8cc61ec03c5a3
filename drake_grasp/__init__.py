"""drake_grasp: a multifingered grasping pipeline for a KUKA iiwa 14 + Allegro hand in Drake.

The package follows the data flow of a grasp: ``objects`` (what is on the table),
``station`` (the simulated robot), ``reach`` (approach among obstacles), ``synthesis``
(where to put the fingertips), ``enclose`` (how to close the fingers), ``adaptation``
(grip, monitor, re-grasp). Each phase has a pure-numpy core and a thin Drake
``LeafSystem``.
"""

__version__ = "0.1.0"
