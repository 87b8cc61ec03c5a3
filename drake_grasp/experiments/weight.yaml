# The weight experiment's controller (drake_grasp.adaptation.controller_config.ControllerConfig);
# fields left out keep the package defaults. SI units.
impedance:
  # Force adaptation's bound: with the grasp centre held, a fixed K_x of 240 / 600 / 1000 N/m
  # drops bottle2 at 359 / 524 / 814 g (0.1 kg/s, seed 0), so the package's 600 would cap it.
  max_stiffness: 1000.0
  # During a gait the squeeze is balanced between the two holding fingertips.
  gait_pinch: true
  # N/m^2, the gait spring: the package's 2000 pulls 0.03 N at 4 mm, so gaits stalled short of p-hat.
  gait_gain: 20000.0
supervisor:
  # Force adaptation reacts fast: K reaches the bound within 0.3 s of the first unstable sample.
  stiffness_rate: 3000.0
  escalate_after: 0.05
  # mu assumed when checking that the two holding fingertips can carry the load.
  gait_friction: 0.35
  # One proactive gait 0.3 s into the hold, on a lifted path (8 mm), and no reactive gaits.
  gait_proactive: 0.3
  gait_reactive: false
  gait_lift: 0.008
gait_search:
  # Relocate the middle fingertip only, for grasps below 1.2 N/N load capacity, by <= 30 mm,
  # when the two staying fingertips hang the object with a 10 mm pendulum margin.
  objective: capacity
  min_margin: 0.01
  max_move: 0.03
  capacity_below: 1.2
  fingers: [2]
