# The default station: iiwa 14 + Allegro right hand, one object on the table.
# Every key is a field of drake_grasp.station.scenario.Scenario (see its docstrings).
plant:
  time_step: 0.001
  contact_model: point          # point | hydroelastic
  discrete_contact_approximation: sap
  friction: 1.0
object:
  name: bottle1
  position: [0.62, 0.0, 0.0]
  yaw: 0.0
models: local                   # local (our SDF files) | drake (package://drake_models, needs network)
