# `make demo`'s scene: the strike target straight ahead with a block in the way, a block to face
# and one to walk to on the right of the path, one behind the character. Each seed but 0 moves
# the character's start by up to 0.3 m and turns it by up to 20 degrees (`padl play --seed`).
blocks:
  - {name: blue, pos: [7.0, 0.0]}
  - {name: green, pos: [3.5, -0.3]}
  - {name: red, pos: [4.5, -3.0]}
  - {name: orange, pos: [9.0, -3.0]}
  - {name: purple, pos: [-2.5, -2.5]}
character: {pos: [0.0, 0.0], heading_deg: 0}
