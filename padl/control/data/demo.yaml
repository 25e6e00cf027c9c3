# `make demo`: the shipped policies through four commands on padl/data/scenes/demo.yaml. Each
# command without `at` starts once the one before succeeded, or after that one's `limit` seconds.
# Blue stands 7 m ahead with green in the way (routing takes the strike around it); once blue
# is down, red lies behind the character on its right; facing red, it has orange on its left.
- {task: "knock over the blue block", skill: "walk forward", limit: 14}
- {task: "turn to face the red block", skill: "walk forward", limit: 8}
- {task: "go to the orange block", skill: "walk forward", limit: 12}
- {task: "", skill: "throw a punch", limit: 4}
