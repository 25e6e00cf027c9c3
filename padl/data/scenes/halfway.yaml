# A block halfway to the target: red 4 m straight ahead, blue 2 m ahead in the way.
# The routing evaluation's scene (docs/control.md, "Routing").
blocks:
  - {name: red, pos: [4.0, 0.0]}
  - {name: blue, pos: [2.0, 0.0]}
character: {pos: [0.0, 0.0], heading_deg: 0}
