# Targets on both sides of the character and one behind a block: red ahead-left, orange
# ahead-right, blue straight ahead with green in the way, purple behind to the left.
blocks:
  - {name: red, pos: [2.5, 2.0]}
  - {name: orange, pos: [2.5, -2.0]}
  - {name: blue, pos: [5.0, 0.0]}
  - {name: green, pos: [2.5, 0.0]}
  - {name: purple, pos: [-2.5, 2.0]}
character: {pos: [0.0, 0.0], heading_deg: 0}
