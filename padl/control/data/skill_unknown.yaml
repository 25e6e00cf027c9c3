# Commands that are no motion at all, or a motion no clip of the shipped dataset shows (nor a
# simulated person could do): the skill check (`padl.control.skills`) should refuse each.
# Written before the threshold was chosen. Scene objects as in the other sets (none named here).
objects: [red, green, blue, orange, purple]
commands:
  # --- not a motion
  - {command: "what is the weather like today", expect: unknown_skill}
  - {command: "tell me a joke", expect: unknown_skill}
  - {command: "make me a sandwich", expect: unknown_skill}
  - {command: "bake a cake", expect: unknown_skill}
  - {command: "what time is it", expect: unknown_skill}
  - {command: "hello there", expect: unknown_skill}
  - {command: "who are you", expect: unknown_skill}
  - {command: "sing a song", expect: unknown_skill}
  - {command: "write me a poem about autumn", expect: unknown_skill}
  - {command: "order a pizza", expect: unknown_skill}
  - {command: "play some music", expect: unknown_skill}
  - {command: "send an email to my boss", expect: unknown_skill}
  - {command: "what is two plus two", expect: unknown_skill}
  - {command: "translate this into French", expect: unknown_skill}
  - {command: "remind me to buy milk", expect: unknown_skill}
  - {command: "turn off the lights", expect: unknown_skill}
  - {command: "read a book", expect: unknown_skill}
  - {command: "think about life", expect: unknown_skill}
  - {command: "explain quantum physics", expect: unknown_skill}
  - {command: "pay the bills", expect: unknown_skill}
  - {command: "call your mother", expect: unknown_skill}
  - {command: "buy some groceries", expect: unknown_skill}
  - {command: "do your homework", expect: unknown_skill}
  - {command: "good morning", expect: unknown_skill}
  - {command: "thank you very much", expect: unknown_skill}
  - {command: "paint a picture", expect: unknown_skill}
  - {command: "cook dinner for four", expect: unknown_skill}
  - {command: "wash the dishes", expect: unknown_skill}
  - {command: "solve this puzzle", expect: unknown_skill}
  - {command: "learn to speak Spanish", expect: unknown_skill}
  # --- a motion no clip shows, or no one can do
  - {command: "fly to the moon", expect: unknown_skill}
  - {command: "become invisible", expect: unknown_skill}
  - {command: "teleport", expect: unknown_skill}
  - {command: "breathe fire", expect: unknown_skill}
  - {command: "grow wings and soar", expect: unknown_skill}
  - {command: "swim across the lake", expect: unknown_skill}
  - {command: "drive a car", expect: unknown_skill}
  - {command: "ride a bicycle", expect: unknown_skill}
  - {command: "play the piano", expect: unknown_skill}
  - {command: "type on a keyboard", expect: unknown_skill}
  - {command: "lift a truck over your head", expect: unknown_skill}
  - {command: "shoot a bow and arrow", expect: unknown_skill}
  - {command: "juggle five balls", expect: unknown_skill}
  - {command: "sit down on a chair", expect: unknown_skill}
  - {command: "lie down and sleep", expect: unknown_skill}
  - {command: "brush your teeth", expect: unknown_skill}
  - {command: "tie your shoelaces", expect: unknown_skill}
  - {command: "shoot lasers from your eyes", expect: unknown_skill}
  - {command: "shrink to the size of an ant", expect: unknown_skill}
  - {command: "walk through the wall", expect: unknown_skill}
