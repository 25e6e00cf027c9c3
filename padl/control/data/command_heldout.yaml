# Held-out commands for the task-command parser: written after the parser's last
# change and run once for the report; never used to change the parser.
objects: [red, green, blue, orange, purple]
commands:
  - {command: "could you knock the cherry red block over", task: strike, object: red, skill: null}
  - {command: "please walk towards the aquamarine box", task: location, object: blue, skill: walk}
  - {command: "face the jade pillar", task: facing, object: green, skill: null}
  - {command: "bash the mauve tower", task: strike, object: purple, skill: bash}
  - {command: "trot over to the pumpkin coloured crate", task: location, object: orange, skill: trot}
  - {command: "look straight at the ultramarine cube", task: facing, object: blue, skill: null}
  - {command: "topple the brick red one", task: strike, object: red, skill: null}
  - {command: "go and stand by the pine green block", task: location, object: green, skill: null}
  - {command: "turn to look at the orchid target", task: facing, object: purple, skill: null}
  - {command: "knock down the block that is the colour of a carrot", task: strike, object: orange, skill: null}
  - {command: "dash to the deep blue column", task: location, object: blue, skill: dash}
  - {command: "pay attention to the rose red box", task: facing, object: red, skill: null}
  - {command: "tip the seafoam green pillar over", task: strike, object: green, skill: null}
  - {command: "shuffle over to the grape block", task: location, object: purple, skill: shuffle}
  - {command: "whirl around to face the apricot tower", task: facing, object: orange, skill: whirl around}
  - {command: "destroy the denim block", task: strike, object: blue, skill: null}
  - {command: "move close to the wine coloured cube", task: location, object: red, skill: null}
  - {command: "watch the kelly green target", task: facing, object: green, skill: null}
  - {command: "kick over the eggplant purple crate", task: strike, object: purple, skill: kick}
  - {command: "skip to the burnt orange box", task: location, object: orange, skill: skip}
  - {command: "stare down the royal blue pillar", task: facing, object: blue, skill: null}
  - {command: "smash the block that looks like a ladybug", task: strike, object: red, skill: null}
  - {command: "get over to the leafy green tower", task: location, object: green, skill: null}
  - {command: "look at the heather block", task: facing, object: purple, skill: null}
  - {command: "push over the saffron cube", task: strike, object: orange, skill: null}
  - {command: "tiptoe to the midnight blue target", task: location, object: blue, skill: tiptoe}
  - {command: "turn so that you face the cranberry pillar", task: facing, object: red, skill: null}
  - {command: "knock the shamrock block down while jumping", task: strike, object: green, skill: jumping}
  - {command: "go right up to the amethyst box", task: location, object: purple, skill: null}
  - {command: "eye the marigold tower", task: facing, object: orange, skill: null}
