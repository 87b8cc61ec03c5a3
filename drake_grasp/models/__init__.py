"""The robot models the package ships (the lowest layer, beside errors and paths).

:mod:`.allegro` is the one description of the Allegro right hand every phase uses (finger
order, joint slices, tip radius, the published chain numbers) and :mod:`.allegro_fk` its
numpy kinematics; :mod:`.iiwa` and :mod:`.table` hold the arm's and the table's numbers;
:mod:`.sdf` writes the SDF files in ``iiwa14/``, ``allegro_right/`` and ``table/`` (each
folder's README gives the sources and licence) that the station loads.
"""
