"""Experiments: whole simulated runs in the station, and the statistics and plots made of them.

- the station check (:mod:`station_check`), the reach (:mod:`reach`), enclose
  (:mod:`enclose`) and synthesis (:mod:`grasp_execution`, :mod:`synthesize`) experiments;
- the adaptation experiments of the HFTS paper, built on one adapted grasp
  (:mod:`episode`): weight (:mod:`weight`, its controller in ``weight.yaml``; Fig. 15) and
  shaking (:mod:`shake`, :mod:`shake_motion`, :mod:`shake_report`; Figs. 20-21), with
  their figures (:mod:`plots`);
- the stability model's training data (:mod:`training_data`), training
  (:mod:`stability_training`) and validation (:mod:`stability_validation`).

The weight and shaking experiments and the training data run on :mod:`drake_grasp.batch`
(their items are the jobs ``weight``, ``shake`` and ``stability-episode``).

This layer sits above :mod:`drake_grasp.pipeline`: it may use every phase and the
pipeline, and nothing below imports it.
"""
