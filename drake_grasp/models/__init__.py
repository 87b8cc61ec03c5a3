"""The robot models the package ships: their published numbers, the SDF files written from
them, and the Allegro hand's description shared by every phase (:mod:`allegro`)."""
