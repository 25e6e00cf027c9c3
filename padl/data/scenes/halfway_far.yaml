# A block halfway to a far target: red 8 m straight ahead, blue 4 m ahead in the way.
# The routing evaluation's second scene (docs/control.md, "Routing"): room to turn back.
blocks:
  - {name: red, pos: [8.0, 0.0]}
  - {name: blue, pos: [4.0, 0.0]}
character: {pos: [0.0, 0.0], heading_deg: 0}
