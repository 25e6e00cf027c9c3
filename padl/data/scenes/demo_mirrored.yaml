# The mirror image of demo.yaml (y -> -y): green now leans left of the path to blue, so routing
# passes it on the right and the strike has to turn back left (docs/results.md, "The demo").
blocks:
  - {name: blue, pos: [7.0, 0.0]}
  - {name: green, pos: [3.5, 0.3]}
  - {name: red, pos: [4.5, 3.0]}
  - {name: orange, pos: [9.0, 3.0]}
  - {name: purple, pos: [-2.5, 2.5]}
character: {pos: [0.0, 0.0], heading_deg: 0}
