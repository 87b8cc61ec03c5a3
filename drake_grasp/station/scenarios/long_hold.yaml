# For long holds (weight and shaking experiments): a 0.5 ms step cuts the creep of a
# held object about 12x against the default 1 ms (docs/contact.md), at about 2.4x the
# wall time.
plant:
  time_step: 0.0005
  contact_model: point
  discrete_contact_approximation: sap
  friction: 1.0
object:
  name: bottle1
  position: [0.62, 0.0, 0.0]
