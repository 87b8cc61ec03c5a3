"""Experiments: whole simulated runs in the station, and the statistics and plots made of them.

The station check (:mod:`station_check`), the reach (:mod:`reach`), enclose
(:mod:`enclose`) and synthesis (:mod:`grasp_execution`, :mod:`synthesize`) experiments; the
adaptation experiments of the HFTS paper, weight (:mod:`weight`, Fig. 15) and shaking
(:mod:`shake`, :mod:`shake_motion`, Figs. 20-21), built on one adapted grasp
(:mod:`episode`); the stability model's training data (:mod:`training_data`) and training
(:mod:`stability_training`); the resumable log of finished runs (:mod:`run_log`).

This layer sits above :mod:`drake_grasp.pipeline`: it may use every phase and the
pipeline, and nothing below imports it.
"""
