# `make demo`: the shipped policies through four commands. Each command without `at` starts once
# the one before succeeded, or after that one's `limit` seconds. The blocks stand on a ring of
# radius 3 m around the character (red, green, blue, orange, purple anticlockwise, the ring turned
# by the seed): once it faces red, purple and orange lie to its right, where the location and
# strike policies do best.
- {task: "turn to face the red block", skill: "walk forward", limit: 5}
- {task: "go to the purple block", skill: "walk forward", limit: 8}
- {task: "knock over the orange block", skill: "walk forward", limit: 10}
- {task: "", skill: "throw a punch", limit: 4}
