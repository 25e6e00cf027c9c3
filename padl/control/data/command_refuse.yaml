# Task commands the parser must not take as one of its tasks. Scene objects: red, green, blue,
# orange, purple. `expect`: "skill" (no object: the command is a skill for the skill policy),
# "unknown_skill" (no object, and a skill no clip is like: `padl.control.skills` refuses it),
# "unsupported" (an object, but no task of padl's covers what is asked), "ambiguous" (a task,
# but no word says which block). Written before the rules that detect them.
objects: [red, green, blue, orange, purple]
commands:
  # --- a skill alone
  - {command: "do a cartwheel", expect: skill}
  - {command: "stand still", expect: skill}
  - {command: "dance", expect: skill}
  - {command: "jump up and down", expect: skill}
  - {command: "do a backflip", expect: skill}
  - {command: "spin around", expect: skill}
  - {command: "crawl on the ground", expect: skill}
  - {command: "throw a punch", expect: skill}
  - {command: "walk like a zombie", expect: skill}
  - {command: "sprint forward", expect: skill}
  - {command: "roll on the floor", expect: skill}
  # --- a skill alone that no clip of the shipped dataset shows (it holds no shield, sword or bow)
  - {command: "raise your shield", expect: unknown_skill}
  - {command: "swing your sword", expect: unknown_skill}
  - {command: "take a bow", expect: unknown_skill}
  # --- an object, but no task covers it
  - {command: "run away from the red block", expect: unsupported}
  - {command: "avoid the blue block", expect: unsupported}
  - {command: "stay away from the green block", expect: unsupported}
  - {command: "don't touch the orange block", expect: unsupported}
  - {command: "walk around the purple block", expect: unsupported}
  - {command: "jump over the red block", expect: unsupported}
  - {command: "pick up the blue block", expect: unsupported}
  - {command: "stack the green block on the red block", expect: unsupported}
  - {command: "throw the orange block", expect: unsupported}
  - {command: "hide behind the purple block", expect: unsupported}
  - {command: "circle the blue block", expect: unsupported}
  - {command: "climb on top of the green block", expect: unsupported}
  - {command: "never go near the red block", expect: unsupported}
  - {command: "carry the orange block to the purple one", expect: unsupported}
  # --- a task, but which block?
  - {command: "go to the block", expect: ambiguous}
  - {command: "knock over the box", expect: ambiguous}
  - {command: "face the target", expect: ambiguous}
  - {command: "knock it over", expect: ambiguous}
  - {command: "look at that one", expect: ambiguous}
  - {command: "walk over to a block", expect: ambiguous}
  - {command: "topple the pillar", expect: ambiguous}
  - {command: "go to one of the blocks", expect: ambiguous}
